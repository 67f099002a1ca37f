"""Motor-driven robots: sidecar motors, motor uncertainty, the electrical plant step, run logs."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from robctl.controllers.base import CapabilityTags, Controller, ControllerTags
from robctl.errors import SpecError
from robctl.experiment import build_experiment
from robctl.motors import MotorParameters, build_motor_box, robot_motors
from robctl.robots import load_robot
from robctl.runlog import read_run
from robctl.runner import run_controller, run_loaded
from robctl.sensors import Sensors, SensorSpec
from robctl.spec import load_spec
from robctl.uncertainty import build_uncertainty
from tests.helpers import ROOT, small_spec


def rled_spec(**overrides) -> dict:
    """A short rled1 experiment driven by a constant armature voltage (test controller below)."""
    spec = {
        "name": "rled",
        "seed": 2,
        "robot": "rled1",
        "plant": "center",
        "nominal": "center",
        "trajectory": {"kind": "constant", "position": 0.0, "duration": 1.0},
        "controller": {"kind": "pd", "kp": 0.0, "kd": 0.0, "current_loop": {"kp": 1.0}},
    }
    spec.update(overrides)
    return spec


class ConstantVoltage(Controller):
    """Test stand-in: v = constant on every joint, no feedback."""

    tags = ControllerTags(capability=CapabilityTags(command_kind="voltage", measures=("q", "current")))
    volts = 0.0

    def compute(self, t, meas, ref):
        self.command[:] = self.volts


def run_constant_voltage(write_spec, tmp_path, volts, name="run.h5", **overrides):
    exp = build_experiment(load_spec(write_spec(rled_spec(**overrides))))
    controller = ConstantVoltage(exp.spec.controller, exp.controller_context())
    controller.volts = volts
    result = run_controller(exp, controller, tmp_path / name)
    return exp, result, read_run(result.path, series=True)


def test_rled1_sidecar_gives_the_benchmark_motor_and_mechanics():
    robot = load_robot("rled1")
    motors = robot_motors(robot)
    assert (motors.R[0], motors.L[0], motors.K_B[0], motors.K_T[0]) == (5.0, 0.025, 0.9, 0.9)
    dyn = robot.dynamics(robot.theta_urdf)
    q = np.array([0.7])
    # M = J + m L0²/3 + M0 L0² + 2 M0 R0²/5, N = (m L0/2 + M0 L0) g (robots/rled1.yaml)
    M = 1.625e-3 + 0.506 * 0.305**2 / 3 + 0.434 * 0.305**2 + 0.4 * 0.434 * 0.023**2
    assert dyn.mass_matrix(q)[0, 0] == pytest.approx(M, rel=1e-9)
    assert dyn.gravity(q)[0] == pytest.approx((0.506 * 0.1525 + 0.434 * 0.305) * 9.81 * np.sin(0.7), rel=1e-9)


def test_torque_driven_robot_has_no_motors_and_rejects_motor_settings(write_spec):
    assert robot_motors(load_robot("planar2")) is None
    assert build_uncertainty(None, load_robot("planar2")).motors is None
    bad = small_spec(uncertainty={"motors": {"scale": 0.1}})
    with pytest.raises(SpecError, match="declares no motors"):
        build_experiment(load_spec(write_spec(bad)))
    with pytest.raises(SpecError, match="voltage disturbance"):
        build_experiment(load_spec(write_spec(small_spec(voltage_disturbance={"kind": "constant", "value": 1.0}))))


def _robot_copy(tmp_path: Path, motors: dict) -> Path:
    urdf = tmp_path / "robots" / "motorbot.urdf"
    urdf.parent.mkdir(exist_ok=True)
    shutil.copy(ROOT / "robots" / "rled1.urdf", urdf)
    side = yaml.safe_load((ROOT / "robots" / "rled1.yaml").read_text())
    side["motors"] = motors
    side.pop("uncertainty")
    urdf.with_suffix(".yaml").write_text(yaml.safe_dump(side))
    return urdf


@pytest.mark.parametrize(
    "motors, message",
    [
        ({"joint9": {"R": 1, "L": 1e-3, "K_B": 0.1, "K_T": 0.1}}, "unknown joint"),
        ({"joint1": {"R": -1, "L": 1e-3, "K_B": 0.1, "K_T": 0.1}}, "greater than 0"),
        ({"joint1": {"R": 1, "L": 1e-3, "K_B": 0.1}}, "Field required"),
        ({"joint1": {"R": 1, "L": 1e-3, "K_B": 0.1, "K_T": 0.1, "kv": 3}}, "Extra inputs"),
    ],
)
def test_bad_sidecar_motors_are_spec_errors(tmp_path, motors, message):
    urdf = _robot_copy(tmp_path, motors)
    with pytest.raises(SpecError, match=message) as err:
        robot_motors(load_robot(str(urdf)))
    assert err.value.path.startswith("motors")


def test_current_derivative_signs_and_stall_current():
    m = MotorParameters(*(np.array([x]) for x in (2.0, 0.01, 0.5, 0.4, 3.0, np.inf)))
    # stall (q̇ = 0): İ = 0 exactly at I = v / R
    assert m.current_derivative(np.array([6.0 / 2.0]), np.zeros(1), np.array([6.0]))[0] == 0.0
    # back-EMF of a link turning forward drives the current negative (gear N = 3: N K_B q̇)
    assert m.current_derivative(np.zeros(1), np.array([1.0]), np.zeros(1))[0] == pytest.approx(-3 * 0.5 / 0.01)
    assert m.torque_constant[0] == pytest.approx(1.2) and m.emf_constant[0] == pytest.approx(1.5)


def test_stall_current_is_v_over_r_in_closed_loop(write_spec, tmp_path):
    """Constant 1 V on the hanging arm: it settles where K_T I = N sin q with I = v/R (q̇ → 0)."""
    exp, result, data = run_constant_voltage(
        write_spec, tmp_path, 1.0, trajectory={"kind": "constant", "position": 0.0, "duration": 8.0}
    )
    assert result.status == "ok"
    current, q = data.series["current"][-1, 0], data.series["q"][-1, 0]
    R = exp.plant_motors.R[0]
    assert current == pytest.approx(1.0 / R, rel=1e-4)
    gravity = exp.plant.gravity(np.array([q]))[0]
    assert exp.plant_motors.torque_constant[0] * current == pytest.approx(gravity, rel=1e-3)
    assert np.all(data.series["voltage"] == 1.0)
    np.testing.assert_allclose(data.series["tau"][:, 0], exp.plant_motors.K_T[0] * data.series["current"][:, 0])


def test_back_emf_opposes_the_motion(write_spec, tmp_path):
    """Shorted motor (v = 0), arm swinging: current opposite to q̇, dissipating energy."""
    _, result, data = run_constant_voltage(
        write_spec,
        tmp_path,
        0.0,
        initial={"dq": 3.0},
        trajectory={"kind": "constant", "position": 0.0, "duration": 0.5},
    )
    current, dq = data.series["current"][:, 0], data.series["dq"][:, 0]
    moving = np.abs(dq) > 0.5
    moving[:20] = False  # the current needs a few L/R to build up from zero
    assert moving.sum() > 100
    assert np.all(np.sign(current[moving]) == -np.sign(dq[moving]))


def _energy_residual(exp, data, volts: float) -> tuple[float, float]:
    """max |Δ(E_mech + ½ L I²) − ∫ (v I − R I²) dt| / max |∫ …|, and that scale (J)."""
    t, q, dq = data.series["time"], data.series["q"], data.series["dq"]
    current = data.series["current"][:, 0]
    R, L = exp.plant_motors.R[0], exp.plant_motors.L[0]
    stored = np.array([exp.plant.energy(a, b) for a, b in zip(q, dq)]) + 0.5 * L * current**2
    power = volts * current - R * current**2
    supplied = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(t))])
    scale = float(np.abs(supplied).max())
    return float(np.abs((stored - stored[0]) - supplied).max()) / scale, scale


def _frictionless_run(write_spec, tmp_path):
    return run_constant_voltage(
        write_spec,
        tmp_path,
        12.0,
        plant={"theta": {"joint1.viscous": 0.0}},
        sensors={"dt": 2e-4},
        trajectory={"kind": "constant", "position": 0.3, "duration": 1.0},
    )


def test_energy_balance_of_the_electromechanical_plant(write_spec, tmp_path):
    """K_T = K_B, no friction: Δ(E_mech + ½ L I²) = ∫ (v I − R I²) dt to integration accuracy.

    The residual (8e-6 at dt = 0.2 ms) is the trapezoid rule's on the logged power: it
    falls as dt² (3.4e-5 at 0.4 ms, 2.1e-6 at 0.1 ms), RK4's own error is far smaller.
    """
    exp, _, data = _frictionless_run(write_spec, tmp_path)
    assert exp.plant_motors.K_T[0] == exp.plant_motors.K_B[0] and exp.plant.viscous[0] == 0.0
    residual, scale = _energy_residual(exp, data, 12.0)
    assert np.ptp(data.series["q"]) > 0.5 and scale > 1.0
    assert residual < 2e-5


def test_energy_balance_fails_when_the_back_emf_is_dropped(write_spec, tmp_path, monkeypatch):
    """The same check detects a plant without back-EMF (so the test above can fail)."""
    monkeypatch.setattr(MotorParameters, "emf_constant", property(lambda self: 0.0 * self.K_B))
    exp, _, data = _frictionless_run(write_spec, tmp_path)
    assert _energy_residual(exp, data, 12.0)[0] > 1e-2


def test_voltage_saturation_and_voltage_disturbance_are_applied(write_spec, tmp_path):
    exp, _, data = run_constant_voltage(
        write_spec, tmp_path, 100.0, voltage_disturbance={"kind": "constant", "value": -2.0}
    )
    limit = exp.plant_motors.voltage_limit[0]
    assert np.all(data.series["voltage_command"] == 100.0)
    assert np.all(data.series["voltage"] == limit) and np.all(data.series["saturated"])
    assert np.all(data.series["voltage_disturbance"] == -2.0)
    # the arm starts at rest: over the first sample I = (v + d₂)/R · (1 − e^(−R dt / L))
    R, L = exp.plant_motors.R[0], exp.plant_motors.L[0]
    assert data.series["current"][1, 0] == pytest.approx((limit - 2.0) / R * (1 - np.exp(-R * exp.dt / L)), rel=1e-3)


def test_motor_box_from_intervals_and_scale():
    robot = load_robot("rled1")
    motors = robot_motors(robot)
    from robctl.motors import MotorIntervals

    box = build_motor_box(MotorIntervals(scale=0.1, R=(4.0, 8.0)), motors, robot.joint_names)
    np.testing.assert_allclose(box.lower, [4.0, 0.0225, 0.81, 0.81])
    np.testing.assert_allclose(box.upper, [8.0, 0.0275, 0.99, 0.99])
    assert box.names == ("joint1.R", "joint1.L", "joint1.K_B", "joint1.K_T") and box.k == 4
    with pytest.raises(SpecError, match="positive") as err:
        build_motor_box(MotorIntervals(L=(-1e-3, 1e-3)), motors, robot.joint_names)
    assert err.value.path == "uncertainty.motors.L"
    assert build_motor_box(None, motors, robot.joint_names).k == 0


def test_plant_and_nominal_motor_choices(write_spec):
    base = rled_spec()
    exp = build_experiment(load_spec(write_spec({**base, "plant": "upper", "nominal": "lower"})))
    box = exp.uncertainty.motors
    np.testing.assert_allclose(exp.plant_motors.vector(), box.upper)
    np.testing.assert_allclose(exp.nominal_motors.vector(), box.lower)
    assert exp.plant_in_set
    # vertex: 3 zonotope generators, then R, L, K_B, K_T
    exp = build_experiment(load_spec(write_spec({**base, "plant": {"vertex": [1, 1, 1, -1, 1, -1, 1]}})))
    np.testing.assert_allclose(exp.plant_motors.vector(), [4.0, 0.03, 0.81, 0.99])
    with pytest.raises(SpecError, match="expected 7 coefficients.*joint1.K_T"):
        build_experiment(load_spec(write_spec({**base, "plant": {"vertex": [1, 1, 1]}})))
    exp = build_experiment(
        load_spec(write_spec({**base, "plant": {"theta": {"joint1.R": 5.5, "link1.m": 1.0}}, "nominal": 0.8}))
    )
    assert exp.plant_motors.R[0] == 5.5 and exp.plant.theta[0] == 1.0
    np.testing.assert_allclose(exp.nominal_motors.vector(), 0.8 * exp.plant_motors.vector())
    exp = build_experiment(load_spec(write_spec({**base, "plant": {"theta": {"joint1.R": 9.0}}})))
    assert not exp.plant_in_set  # R = 9 Ω is outside [4, 6]
    a = build_experiment(load_spec(write_spec({**base, "plant": "random"}))).plant_motors.vector()
    b = build_experiment(load_spec(write_spec({**base, "plant": "random"}))).plant_motors.vector()
    np.testing.assert_array_equal(a, b)
    assert exp.uncertainty.motors.contains(a)


def test_substeps_resolve_the_electrical_time_constant(write_spec, tmp_path):
    robot_urdf = _robot_copy(tmp_path, {"joint1": {"R": 5.0, "L": 1e-3, "K_B": 0.9, "K_T": 0.9}})
    spec = rled_spec(robot=str(robot_urdf))
    exp = build_experiment(load_spec(write_spec(spec)))
    assert exp.substeps == 25  # L/R = 0.2 ms, five RK4 steps per time constant, dt = 1 ms
    with pytest.raises(SpecError, match="electrical time constant") as err:
        build_experiment(load_spec(write_spec({**spec, "simulation": {"substeps": 2}})))
    assert err.value.path == "simulation.substeps"
    assert build_experiment(load_spec(write_spec(rled_spec()))).substeps == 1


def test_sensors_hide_the_channels_a_controller_does_not_measure():
    sensors = Sensors(
        SensorSpec(velocity_noise=0.1), 2, np.random.default_rng(0), motors=True, measures=("q", "current")
    )
    meas = sensors.measure(np.ones(2), np.ones(2), np.ones(2), np.array([0.5, -0.5]))
    assert np.all(np.isnan(meas.dq)) and np.all(np.isnan(meas.tau))
    np.testing.assert_array_equal(meas.current, [0.5, -0.5])
    full = Sensors(SensorSpec(), 2, np.random.default_rng(0))
    meas = full.measure(np.ones(2), 2 * np.ones(2), 3 * np.ones(2))
    assert meas.current is None and np.all(meas.dq == 2.0) and np.all(meas.tau == 3.0)


def test_torque_robot_run_logs_no_motor_series(write_spec, tmp_path):
    [result] = run_loaded(
        load_spec(
            write_spec(
                small_spec(
                    trajectory={"kind": "sinusoid", "amplitude": [0.5, 0.4], "omega": [2.0, 3.0], "duration": 0.1}
                )
            )
        ),
        out_dir=tmp_path,
    )
    data = read_run(result.path, series=True)
    assert "current" not in data.series and "voltage" not in data.series
    assert "rms_current_A" not in result.summary and data.attrs["command_kind"] == "torque"


# -- actuator limits and the initial current ------------------------------------------


def test_voltage_limit_of_the_spec_overrides_the_sidecar(write_spec, tmp_path):
    exp, _, data = run_constant_voltage(
        write_spec,
        tmp_path,
        100.0,
        actuators={"voltage_limit": 10.0},
        trajectory={"kind": "constant", "position": 0.0, "duration": 0.05},
    )
    assert exp.plant_motors.voltage_limit[0] == exp.nominal_motors.voltage_limit[0] == 10.0
    assert np.all(data.series["voltage"] == 10.0) and np.all(data.series["saturated"])
    np.testing.assert_array_equal(data.groups["plant"]["voltage_limit"], [10.0])
    assert exp.controller_context().motors.voltage_limit[0] == 10.0  # a known constant: controllers see it
    with pytest.raises(SpecError, match="no motors") as err:
        build_experiment(load_spec(write_spec(small_spec(actuators={"voltage_limit": 10.0}))))
    assert err.value.path == "actuators.voltage_limit"
    with pytest.raises(SpecError, match="limits must be positive"):
        load_spec(write_spec(rled_spec(actuators={"voltage_limit": [-1.0]})))


def test_torque_limit_of_a_motor_robot_is_a_current_limit(write_spec, tmp_path):
    """24 V on the hanging arm, τ_max = 1 N·m: I held at τ_max/K_T, the arm settles where N sin q = τ_max.

    A held current adds no electrical damping: a damped link (0.5 N·m·s/rad) settles in 2 s.
    """
    trajectory = {"kind": "constant", "position": 0.0, "duration": 2.0}
    exp, result, data = run_constant_voltage(
        write_spec,
        tmp_path,
        24.0,
        actuators={"torque_limit": 1.0},
        trajectory=trajectory,
        plant={"theta": {"joint1.viscous": 0.5}},
    )
    assert result.status == "ok"
    i_max = 1.0 / exp.plant_motors.K_T[0]
    np.testing.assert_allclose(exp.current_limit, [i_max])
    current, tau = data.series["current"][:, 0], data.series["tau"][:, 0]
    assert current.max() <= i_max and np.abs(tau).max() <= 1.0 + 1e-12
    held = current == i_max
    assert held[100:].all()  # the 4.8 A stall current is far above the 1.11 A limit: held from early on
    assert np.all(data.series["saturated"][held]) and not data.series["saturated"][0]
    N = exp.plant.gravity(np.array([np.pi / 2]))[0]  # gravity torque amplitude N, N·m
    assert data.series["q"][-1, 0] == pytest.approx(np.arcsin(1.0 / N), abs=1e-3)
    np.testing.assert_allclose(data.groups["plant"]["current_limit"], [i_max])
    # the same run without the limit goes far beyond it (so the checks above can fail)
    _, _, free = run_constant_voltage(
        write_spec, tmp_path, 24.0, name="free.h5", trajectory={**trajectory, "duration": 0.1}
    )
    assert free.series["current"][:, 0].max() > 3 * i_max
    # no saturation: no current limit either
    off, _, unlimited = run_constant_voltage(
        write_spec,
        tmp_path,
        24.0,
        name="off.h5",
        actuators={"torque_limit": 1.0, "saturate": False},
        trajectory={**trajectory, "duration": 0.1},
    )
    assert unlimited.series["current"][:, 0].max() > 3 * i_max


def test_current_loop_limits_its_desired_current(write_spec, tmp_path):
    spec = rled_spec(
        actuators={"torque_limit": 0.5},
        trajectory={"kind": "constant", "position": 1.0, "duration": 0.2},
        controller={"kind": "pd", "kp": 400, "kd": 10, "current_loop": {"kp": 20.0, "ki": 100.0}},
    )
    [result] = run_loaded(load_spec(write_spec(spec)), out_dir=tmp_path)
    data = read_run(result.path, series=True)
    nominal_limit = 0.5 / 0.9  # τ_max / (N K_T0), A
    desired = data.series["controller/current_des"][:, 0]
    assert desired.max() == pytest.approx(nominal_limit, rel=1e-12)
    assert data.series["tau_command"][:, 0].max() > 10 * 0.5  # the inner PD asks for far more
    assert data.series["current"][:, 0].max() <= nominal_limit + 1e-12


def test_initial_current(write_spec, tmp_path):
    """I(0) = 2 A, v = 0: the current decays as I(0) e^(−R t / L) over the first sample."""
    exp, _, data = run_constant_voltage(
        write_spec,
        tmp_path,
        0.0,
        initial={"current": 2.0},
        trajectory={"kind": "constant", "position": 0.0, "duration": 0.05},
    )
    current = data.series["current"][:, 0]
    R, L = exp.plant_motors.R[0], exp.plant_motors.L[0]
    assert current[0] == 2.0 and data.series["tau"][0, 0] == pytest.approx(2.0 * exp.plant_motors.K_T[0])
    assert current[1] == pytest.approx(2.0 * np.exp(-R * exp.dt / L), rel=2e-3)
    _, _, rest = run_constant_voltage(
        write_spec, tmp_path, 0.0, name="rest.h5", trajectory={"kind": "constant", "position": 0.0, "duration": 0.05}
    )
    assert np.all(rest.series["current"] == 0.0)  # default 0 A
    with pytest.raises(SpecError, match="no motors") as err:
        build_experiment(load_spec(write_spec(small_spec(initial={"current": 1.0}))))
    assert err.value.path == "initial.current"
    with pytest.raises(SpecError, match="current limit") as err:
        build_experiment(load_spec(write_spec(rled_spec(initial={"current": 2.0}, actuators={"torque_limit": 1.0}))))
    assert err.value.path == "initial.current"


def test_plant_hash_covers_the_motors(write_spec, tmp_path):
    """Runs whose links agree but motors differ are different plants (compare refuses them)."""
    import hashlib

    def run_hash(spec, name):
        [result] = run_loaded(load_spec(write_spec(spec, f"{name}.yaml")), out_dir=tmp_path / name)
        data = read_run(result.path)
        return data.attrs["plant_sha256"], data.groups["plant"]["theta"]

    short = {"kind": "constant", "position": 0.0, "duration": 0.02}
    center, theta_c = run_hash(rled_spec(trajectory=short), "center")
    other, theta_o = run_hash(rled_spec(trajectory=short, plant={"theta": {"joint1.R": 5.5}}), "other")
    np.testing.assert_array_equal(theta_c, theta_o)
    assert center != other
    torque, theta = run_hash(small_spec(trajectory={**short, "duration": 0.02}), "torque")
    assert torque == hashlib.sha256(np.ascontiguousarray(theta).tobytes()).hexdigest()  # unchanged for torque robots
