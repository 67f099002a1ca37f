"""Controllers of motor-driven robots (seed 004): observer, adaptive backstepping, passivity observer,
current loop for torque controllers, and what those controllers may see."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from robctl.controllers.rled_adaptive_backstepping import HighPassObserver, RledAdaptiveBackstepping
from robctl.controllers.rled_passivity_observer import RledPassivityObserver
from robctl.errors import SpecError
from robctl.experiment import build_experiment
from robctl.runlog import read_run
from robctl.runner import run_controller, run_loaded
from robctl.spec import load_spec
from tests.helpers import small_spec

ADAPTIVE = {"kind": "rled_adaptive_backstepping", "k1": 4.0, "gamma1": 20, "gamma2": 2, "gamma3": 5}
PASSIVITY = {"kind": "rled_passivity_observer", "kd": 3.6}
UNCERTAINTY = {
    "payload": {"link": "load", "mass": [0.0, 0.2]},
    "friction": {"viscous": [0.01, 0.025], "armature": [1.3e-3, 1.95e-3]},
    "motors": {"R": [4.0, 6.0], "L": [0.02, 0.03], "K_B": [0.81, 0.99], "K_T": [0.81, 0.99]},
}


def rled_spec(duration: float = 2.0, **overrides) -> dict:
    """rled1 tracking 1 + sin t (seed 004 Sec. IV) with both controllers, bounded d₁ and d₂."""
    spec = {
        "name": "rled",
        "seed": 5,
        "robot": "rled1",
        "uncertainty": UNCERTAINTY,
        "nominal": "center",
        "plant": "upper",
        "trajectory": {"kind": "sinusoid", "offset": 1.0, "amplitude": 1.0, "omega": 1.0, "duration": duration},
        "initial": {"q_offset": 0.1},
        "disturbance": {"kind": "sinusoid", "amplitude": 0.05, "omega": 3.0},
        "voltage_disturbance": {"kind": "sinusoid", "amplitude": 0.5, "omega": 7.0},
        "controllers": [ADAPTIVE, PASSIVITY],
    }
    spec.update(overrides)
    return spec


def test_observer_converges_to_the_true_velocity_on_a_known_trajectory():
    """q − q_d = 0.3 sin 2t: the eq. (18) estimate of q̇ − q̇_d converges, error ∝ 1/k0."""
    dt, p = 1e-3, np.array([10.0])
    t = np.arange(0.0, 3.0, dt)
    x1, dx1 = 0.3 * np.sin(2 * t), 0.6 * np.cos(2 * t)
    errors = []
    for k0 in (100.0, 400.0):
        obs = HighPassObserver(p, np.array([k0]), dt)
        st = obs.initial_state()
        estimate = np.array([obs.estimate(np.array([x]), st)[0] - p[0] * x for x in x1])  # ẋ̄1 = x̂̄2 − p x̄1
        late = t > 1.0
        errors.append(np.abs(estimate[late] - dx1[late]).max())
        # x̂̄2 = k0/(s + k0) x̄2: the steady error is |(jω)/(jω + k0)| |x̄2| ≤ ω/k0 · max|x̄2|
        assert errors[-1] < 2.0 / k0 * (p[0] * 0.3 + 0.6) * 1.2
    assert errors[1] < errors[0] / 3.0


@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_adaptive_controller_tracks_and_its_error_falls(write_spec, tmp_path):
    """Seed 004 Fig. 1: the adaptive controller's error decays; the passivity one's does not."""
    spec = rled_spec(
        duration=6.0, disturbance=None, voltage_disturbance=None, plant={"vertex": [-1, 1, 1, 1, -1, -1, -1]}
    )
    adaptive, passivity = run_loaded(load_spec(write_spec(spec)), out_dir=tmp_path)
    windows = {}
    for result in (adaptive, passivity):
        assert result.status == "ok"
        data = read_run(result.path, series=["time", "q", "q_des"])
        t, e = data.series["time"], np.abs(data.series["q_des"] - data.series["q"])[:, 0]
        windows[result.kind] = [e[(t >= a) & (t < a + 2)].max() for a in (1.0, 4.0)]
    early, late = windows["rled_adaptive_backstepping"]  # measured: 4.7e-3, 6.4e-4 rad
    assert late < 0.3 * early and late < 1e-3
    assert late < 0.1 * min(windows["rled_passivity_observer"])


@pytest.mark.parametrize("vertex", ["lower", "upper", [-1, 1, 1, 1, -1, -1, -1], [1, -1, -1, -1, 1, 1, 1]])
@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_both_controllers_keep_all_signals_bounded_on_vertex_plants(write_spec, tmp_path, vertex):
    plant = vertex if isinstance(vertex, str) else {"vertex": vertex}
    loaded = load_spec(write_spec(rled_spec(plant=plant)))
    assert build_experiment(loaded).plant_in_set
    for result in run_loaded(loaded, out_dir=tmp_path):
        assert result.status == "ok", result.reason
        data = read_run(result.path, series=True)
        for name, series in data.series.items():
            if name not in ("dq_meas", "tau_meas"):  # not measured: NaN by design
                assert np.all(np.isfinite(series)), name
        assert np.abs(data.series["q_des"] - data.series["q"]).max() <= 0.1 + 1e-9
        assert np.abs(data.series["q_des"] - data.series["q"])[-500:].max() < 0.05  # no drift
        assert np.abs(data.series["current"]).max() < 5.0  # A; 1 + sin t needs about 2.7 A
        assert np.abs(data.series["voltage"]).max() <= 24.0  # the motor's limit
        if result.kind == "rled_adaptive_backstepping":  # estimates stay in the told set (projection)
            electrical = data.series["controller/electrical_hat"]
            assert np.all(electrical >= [4.0, 0.81, 0.02]) and np.all(electrical <= [6.0, 0.99, 0.03])
            inv_kt = data.series["controller/inv_torque_constant_hat"]
            assert np.all(inv_kt >= 1 / 0.99 - 1e-12) and np.all(inv_kt <= 1 / 0.81 + 1e-12)


def test_projection_keeps_the_mechanical_estimate_in_the_set_from_an_off_centre_nominal(write_spec, tmp_path):
    """Nominal at the lower vertex, plant at the upper one: θ̂ stays in the set's interval hull."""
    spec = rled_spec(duration=1.0, nominal="lower", controllers=None, controller={**ADAPTIVE, "gamma1": 2000.0})
    exp = build_experiment(load_spec(write_spec(spec)))
    result = run_controller(exp, exp.make_controller(0), tmp_path / "p.h5")
    theta_hat = read_run(result.path, series=["controller/theta_hat"]).series["controller/theta_hat"]
    Z = exp.uncertainty.parameters
    slack = 1e-9 * (1 + np.abs(Z.center))
    assert np.all(theta_hat >= Z.center - Z.radius - slack) and np.all(theta_hat <= Z.center + Z.radius + slack)
    assert np.ptp(theta_hat, axis=0).max() > 1e-3  # it did adapt
    np.testing.assert_allclose(theta_hat[0], exp.nominal.theta)


class _Spy:
    """Records what a controller's compute receives."""

    def __init__(self):
        self.dq, self.tau, self.current = [], [], []

    def wrap(self, controller):
        compute = controller.compute

        def spy(t, meas, ref):
            self.dq.append(meas.dq.copy())
            self.tau.append(meas.tau.copy())
            self.current.append(meas.current.copy())
            compute(t, meas, ref)

        controller.compute = spy
        return controller


@pytest.mark.parametrize("cls", [RledAdaptiveBackstepping, RledPassivityObserver])
def test_controllers_receive_only_q_and_current(write_spec, tmp_path, cls):
    """q̇ and τ arrive as NaN (a finite command proves they are unused); the context holds no plant."""
    loaded = load_spec(write_spec(rled_spec(duration=0.3, plant="upper", nominal="lower")))
    exp = build_experiment(loaded)
    index = 0 if cls is RledAdaptiveBackstepping else 1
    controller = exp.make_controller(index)
    assert type(controller) is cls and set(cls.tags.capability.measures) == {"q", "current"}
    ctx = controller.ctx
    # the context carries the nominal (lower) motors and model, never the plant's (upper)
    np.testing.assert_array_equal(ctx.motors.vector(), exp.nominal_motors.vector())
    assert not np.allclose(ctx.motors.vector(), exp.plant_motors.vector())
    np.testing.assert_array_equal(ctx.nominal.theta, exp.nominal.theta)
    field_values = [getattr(ctx, f.name) for f in dataclasses.fields(ctx)]  # the reference is a field
    assert not any(v is exp.plant or v is exp.plant_motors for v in field_values)
    spy = _Spy()
    result = run_controller(exp, spy.wrap(controller), tmp_path / "spy.h5")
    assert result.status == "ok" and len(spy.dq) == exp.n_samples
    assert np.all(np.isnan(spy.dq)) and np.all(np.isnan(spy.tau))
    assert np.all(np.isfinite(spy.current))
    data = read_run(result.path, series=["voltage_command", "dq_meas"])
    assert np.all(np.isfinite(data.series["voltage_command"])) and np.all(np.isnan(data.series["dq_meas"]))


def test_rerun_after_reset_is_identical(write_spec, tmp_path):
    exp = build_experiment(load_spec(write_spec(rled_spec(duration=0.3))))
    controller = exp.make_controller(0)
    first = run_controller(exp, controller, tmp_path / "a.h5")
    second = run_controller(exp, controller, tmp_path / "b.h5")
    a = read_run(first.path, series=["voltage_command"]).series["voltage_command"]
    b = read_run(second.path, series=["voltage_command"]).series["voltage_command"]
    np.testing.assert_array_equal(a, b)


def test_computed_torque_with_current_loop_runs_on_rled1(write_spec, tmp_path):
    ct = {"kind": "computed_torque", "kp": 100, "kd": 20, "current_loop": {"kp": 20.0, "ki": 200.0}}
    [result] = run_loaded(
        load_spec(write_spec(rled_spec(controllers=None, controller=ct, plant="center"))), out_dir=tmp_path
    )
    assert result.status == "ok"
    data = read_run(result.path, series=True)
    assert data.attrs["command_kind"] == "voltage"
    assert np.abs(data.series["q_des"] - data.series["q"])[-1000:].max() < 0.01
    # the current follows the current loop's I* = τ / K_T, which is logged, and /tau_command is τ
    current_des = data.series["controller/current_des"][-1000:, 0]
    assert np.abs(data.series["current"][-1000:, 0] - current_des).max() < 0.05
    np.testing.assert_allclose(data.series["tau_command"][-1000:, 0], 0.9 * current_des)
    assert {"rms_current_A", "max_voltage_V", "voltage_chattering_V_per_s"} <= set(result.summary)
    assert result.summary["const.current_loop_kp"] == 20.0


def test_actuator_mismatches_are_spec_errors(write_spec):
    ct = {"kind": "computed_torque"}
    with pytest.raises(SpecError, match="current_loop") as err:
        build_experiment(load_spec(write_spec(rled_spec(controllers=None, controller=ct)))).make_controller(0)
    assert err.value.path == "controller" and err.value.line is not None
    with pytest.raises(SpecError, match="declares no motors"):
        build_experiment(load_spec(write_spec(small_spec(controller=ADAPTIVE)))).make_controller(0)
    looped = {**ct, "current_loop": {"kp": 5.0}}
    with pytest.raises(SpecError, match="torque-driven") as err:
        build_experiment(load_spec(write_spec(small_spec(controller=looped)))).make_controller(0)
    assert err.value.path == "controller.current_loop"
    with pytest.raises(SpecError, match="commands voltages"):
        build_experiment(
            load_spec(write_spec(rled_spec(controllers=None, controller={**ADAPTIVE, "current_loop": {"kp": 5.0}})))
        ).make_controller(0)


@pytest.mark.parametrize(
    "change, path",
    [({"k0": 0.0}, "k0"), ({"k2": -1.0}, "k2"), ({"gamma1": [1.0, 2.0]}, "gamma1"), ({"gamma3": [1.0, 1.0]}, "gamma3")],
)
def test_bad_gains_are_spec_errors(write_spec, change, path):
    spec = rled_spec(controllers=None, controller={**ADAPTIVE, **change})
    with pytest.raises(SpecError) as err:
        build_experiment(load_spec(write_spec(spec))).make_controller(0)
    assert err.value.path == f"controller.{path}"


def test_trusca_experiment_spec_is_valid_and_has_both_controllers():
    from tests.helpers import ROOT

    loaded = load_spec(ROOT / "experiments" / "trusca_rled_adaptive.yaml")
    exp = build_experiment(loaded)
    kinds = [exp.make_controller(i).params.kind for i in range(2)]
    assert kinds == ["rled_adaptive_backstepping", "rled_passivity_observer"]
    assert exp.plant_in_set and exp.plant_motors is not None
    assert exp.spec.voltage_disturbance_list and exp.spec.disturbance_list
