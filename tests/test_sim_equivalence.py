"""The simulator's hot paths equal straightforward implementations of the same formulas.

robctl.integrators.RK4, robctl.motors.ElectromechanicalRK4, robctl.sensors.Sensors,
the closed loop of robctl.sim.simulate (torque- and motor-driven), computed torque,
the RLED adaptive backstepping step and the joint-torque regressor are written for speed
(preallocated stage tables and buffers, in-place numpy calls). Each test runs
one of them next to a textbook version written out here with the same
floating-point operations in the same order and requires identical results,
bit for bit. The true perturbation the simulator logs is computed by a different
but equivalent formula (polarisation of RNEA instead of M, C matrices), and the
backstepping step uses numpy's dot where the formulas read matmul (either may sum
in another order on another BLAS), so those two are compared to 1e-12 of their scale.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest

from robctl.controllers import Measurement, ReferenceSample
from robctl.disturbance import Disturbance
from robctl.experiment import STREAM_DISTURBANCE, STREAM_SENSORS, STREAM_VOLTAGE_DISTURBANCE, build_experiment, rng_for
from robctl.integrators import RK4, InPlaceFriction
from robctl.motors import ElectromechanicalRK4
from robctl.robots import load_robot
from robctl.runner import series_layout
from robctl.sensors import Sensors, SensorSpec
from robctl.sim import _BoundLog, simulate
from robctl.spec import load_spec
from tests.helpers import ROOT, motor_planar2, small_spec


def identical(a: np.ndarray, b: np.ndarray) -> bool:
    """Bitwise equal arrays (NaN where NaN)."""
    return a.shape == b.shape and np.array_equal(a, b, equal_nan=True)


def with_friction(robot_name: str, viscous: float, coulomb: float):
    robot = load_robot(robot_name)
    theta = robot.theta_urdf.copy()
    theta[robot.joint_param_slice("viscous")] = viscous
    theta[robot.joint_param_slice("coulomb")] = coulomb
    theta[robot.joint_param_slice("armature")] = 0.1
    return robot, robot.dynamics(theta)


# -- textbook versions -----------------------------------------------------------------


def textbook_rk4(plant, q, v, tau, h):
    """One classical RK4 step of q̈ = ABA(q, q̇, τ − f(q̇)); returns the new (q, q̇)."""

    def acc(q, v):
        return pin.aba(plant.model, plant.data, q, v, tau - plant.friction(v))

    hh = 0.5 * h
    a1 = acc(q, v)
    v2 = v + hh * a1
    a2 = acc(q + hh * v, v2)
    v3 = v + hh * a2
    a3 = acc(q + hh * v2, v3)
    v4 = v + h * a3
    a4 = acc(q + h * v3, v4)
    h6 = h / 6.0
    return q + h6 * (v + v4 + 2.0 * (v2 + v3)), v + h6 * (a1 + a4 + 2.0 * (a2 + a3))


def textbook_electromechanical_rk4(plant, motors, q, v, current, voltage, tau_d, h):
    """One RK4 step of seed 004 eq. (1)-(3).

    q̈ = ABA(q, q̇, N K_T I + d₁ − f(q̇)), İ = (v − R I − N K_B q̇) / L.
    """

    def derivatives(q, v, current):
        tau = motors.torque_constant * current - plant.friction(v)
        if tau_d is not None:
            tau = tau + tau_d
        return (
            pin.aba(plant.model, plant.data, q, v, tau),
            (voltage - motors.R * current - motors.emf_constant * v) / motors.L,
        )

    hh = 0.5 * h
    a1, c1 = derivatives(q, v, current)
    v2, i2 = v + hh * a1, current + hh * c1
    a2, c2 = derivatives(q + hh * v, v2, i2)
    v3, i3 = v + hh * a2, current + hh * c2
    a3, c3 = derivatives(q + hh * v2, v3, i3)
    v4, i4 = v + h * a3, current + h * c3
    a4, c4 = derivatives(q + h * v3, v4, i4)
    h6 = h / 6.0
    return (
        q + h6 * (v + v4 + 2.0 * (v2 + v3)),
        v + h6 * (a1 + a4 + 2.0 * (a2 + a3)),
        current + h6 * (c1 + c4 + 2.0 * (c2 + c3)),
    )


class TextbookSensors:
    """The sensor model of robctl/sensors.py's docstring, written plainly (new arrays everywhere)."""

    def __init__(self, spec: SensorSpec, n, rng, motors, measures):
        self.spec, self.n, self.rng, self.est = spec, n, rng, spec.velocity_estimator
        self.motors, self.measures = motors, measures

    def position(self, q):
        out = q + self.rng.normal(0.0, self.spec.position_noise, self.n) if self.spec.position_noise else q.copy()
        if self.spec.quantization:
            out = np.round(out / self.spec.quantization) * self.spec.quantization
        return out

    def reset(self, q0, dq0):
        self.q_prev = self.position(q0)
        self.diffs = np.tile(dq0, (self.est.window, 1))
        self.count = 0

    def measure(self, q, dq, tau, current):
        qm = self.position(q)
        im = None
        if self.motors:
            im = (
                current + self.rng.normal(0.0, self.spec.current_noise, self.n)
                if self.spec.current_noise
                else current.copy()
            )
            if "current" not in self.measures:
                im = np.full(self.n, np.nan)
        if self.est.kind == "exact":
            dqm = dq + self.rng.normal(0.0, self.spec.velocity_noise, self.n) if self.spec.velocity_noise else dq.copy()
        else:
            diff = (qm - self.q_prev) / self.spec.dt if self.count else self.diffs[-1].copy()
            if self.est.kind == "finite_difference":
                dqm = diff
            else:
                self.diffs[self.count % self.est.window] = diff
                dqm = self.diffs.mean(axis=0)
            self.q_prev = qm
            self.count += 1
        taum = tau + self.rng.normal(0.0, self.spec.torque_noise, self.n) if self.spec.torque_noise else tau.copy()
        if "dq" not in self.measures:
            dqm = np.full(self.n, np.nan)
        if "tau" not in self.measures:
            taum = np.full(self.n, np.nan)
        return qm, dqm, taum, im


def textbook_closed_loop(exp, controller) -> dict[str, np.ndarray]:
    """The closed loop of robctl/sim.py's docstring for a torque-driven robot, written plainly."""
    spec, n, N = exp.spec, exp.robot.n, exp.n_samples
    h = exp.dt / exp.substeps
    sensors = TextbookSensors(
        spec.sensors, n, rng_for(spec.seed, STREAM_SENSORS), False, controller.tags.capability.measures
    )
    disturbance = Disturbance(spec.disturbance_list, n, exp.dt, N, rng_for(spec.seed, STREAM_DISTURBANCE))
    limit = exp.torque_limit if spec.actuators.saturate else np.full(n, np.inf)
    log = {
        name: np.zeros((N, n))
        for name in ("q", "dq", "q_meas", "dq_meas", "tau_meas", "tau", "tau_command", "saturated", "disturbance")
    }
    log.update({f"controller/{name}": np.zeros((N, *value.shape)) for name, value in controller.signals.items()})
    q, v, tau = exp.q0.copy(), exp.dq0.copy(), np.zeros(n)
    ref = exp.reference
    controller.reset()
    sensors.reset(q, v)
    for k in range(N):
        log["q"][k], log["dq"][k] = q, v
        qm, dqm, taum, _ = sensors.measure(q, v, tau, None)
        log["q_meas"][k], log["dq_meas"][k], log["tau_meas"][k] = qm, dqm, taum
        d = disturbance(k, exp.time[k], ref.q[k] - q, ref.dq[k] - v) if disturbance.active else np.zeros(n)
        log["disturbance"][k] = d
        out = controller.step(
            exp.time[k], Measurement(qm, dqm, taum), ReferenceSample(ref.q[k], ref.dq[k], ref.ddq[k], ref.dddq[k])
        )
        log["tau_command"][k] = out.command
        tau = np.clip(out.command, -limit, limit)
        log["saturated"][k] = tau != out.command
        log["tau"][k] = tau
        for name, value in out.signals.items():
            log[f"controller/{name}"][k] = value
        for _ in range(exp.substeps):
            q, v = textbook_rk4(exp.plant, q, v, tau + d if disturbance.active else tau, h)
    return log


def textbook_motor_closed_loop(exp, controller) -> dict[str, np.ndarray]:
    """The closed loop of robctl/sim.py's docstring for a motor-driven robot, written plainly."""
    spec, n, N, motors = exp.spec, exp.robot.n, exp.n_samples, exp.plant_motors
    h = exp.dt / exp.substeps
    sensors = TextbookSensors(
        spec.sensors, n, rng_for(spec.seed, STREAM_SENSORS), True, controller.tags.capability.measures
    )
    d1 = Disturbance(spec.disturbance_list, n, exp.dt, N, rng_for(spec.seed, STREAM_DISTURBANCE))
    d2 = Disturbance(spec.voltage_disturbance_list, n, exp.dt, N, rng_for(spec.seed, STREAM_VOLTAGE_DISTURBANCE))
    limit = motors.voltage_limit if spec.actuators.saturate else np.full(n, np.inf)
    names = (
        "q",
        "dq",
        "q_meas",
        "dq_meas",
        "tau_meas",
        "current_meas",
        "tau",
        "tau_command",
        "saturated",
        "disturbance",
        "current",
        "voltage",
        "voltage_command",
        "voltage_disturbance",
    )
    log = {name: np.zeros((N, n)) for name in names}
    log.update({f"controller/{name}": np.zeros((N, *value.shape)) for name, value in controller.signals.items()})
    q, v, current = exp.q0.copy(), exp.dq0.copy(), np.zeros(n)
    ref = exp.reference
    controller.reset()
    sensors.reset(q, v)
    for k in range(N):
        t, e, de = exp.time[k], ref.q[k] - q, ref.dq[k] - v
        tau = motors.torque_constant * current
        log["q"][k], log["dq"][k], log["current"][k], log["tau"][k] = q, v, current, tau
        qm, dqm, taum, im = sensors.measure(q, v, tau, current)
        log["q_meas"][k], log["dq_meas"][k], log["tau_meas"][k], log["current_meas"][k] = qm, dqm, taum, im
        d = d1(k, t, e, de) if d1.active else np.zeros(n)
        log["disturbance"][k] = d
        out = controller.step(
            t, Measurement(qm, dqm, taum, im), ReferenceSample(ref.q[k], ref.dq[k], ref.ddq[k], ref.dddq[k])
        )
        voltage = np.clip(out.command, -limit, limit)
        log["voltage_command"][k], log["voltage"][k] = out.command, voltage
        log["saturated"][k] = voltage != out.command
        torque_command = getattr(controller, "torque_command", None)
        log["tau_command"][k] = tau if torque_command is None else torque_command
        vd = d2(k, t, e, de) if d2.active else np.zeros(n)
        log["voltage_disturbance"][k] = vd
        for name, value in out.signals.items():
            log[f"controller/{name}"][k] = value
        for _ in range(exp.substeps):
            q, v, current = textbook_electromechanical_rk4(
                exp.plant, motors, q, v, current, voltage + vd, d if d1.active else None, h
            )
    return log


def run_simulate(exp, controller) -> dict[str, np.ndarray]:
    buffers = {name: np.zeros((exp.n_samples, *s.shape)) for name, s in series_layout(exp, controller).items()}
    result = simulate(exp, controller, buffers)
    assert result.status == "ok"
    return buffers


# -- integrators -----------------------------------------------------------------------


@pytest.mark.parametrize("robot_name, viscous, coulomb", [("planar2", 0.0, 0.0), ("ur5", 1.0, 0.0), ("ur5", 0.5, 0.3)])
def test_rk4_steps_equal_the_textbook_formulas_bitwise(robot_name, viscous, coulomb):
    robot, plant = with_friction(robot_name, viscous, coulomb)
    rng = np.random.default_rng(1)
    q, v = rng.uniform(-1, 1, robot.n), rng.uniform(-1, 1, robot.n)
    tau = plant.gravity(q) + rng.uniform(-2, 2, robot.n)
    rk4 = RK4(plant, 1e-3)
    rk4.reset(q, v)
    for _ in range(200):
        q, v = textbook_rk4(plant, q, v, tau, 1e-3)
        rk4.step(tau)
        assert identical(rk4.q, q) and identical(rk4.v, v)
    assert np.all(np.isfinite(q)) and np.abs(v).max() > 0.1  # a real, finite motion


def test_in_place_friction_equals_dynamics_friction_bitwise():
    for viscous, coulomb in ((0.0, 0.0), (1.3, 0.0), (0.7, 0.4)):
        robot, plant = with_friction("ur5", viscous, coulomb)
        friction = InPlaceFriction(plant)
        for v in np.random.default_rng(2).uniform(-3, 3, (100, robot.n)):
            assert identical(friction(v), plant.friction(v))


@pytest.mark.parametrize("robot_name", ["rled1", "motor2"])
def test_electromechanical_rk4_equals_the_textbook_formulas_bitwise(robot_name, tmp_path):
    from robctl.motors import robot_motors

    robot = load_robot(str(motor_planar2(tmp_path)) if robot_name == "motor2" else robot_name)
    plant, motors = robot.dynamics(robot.theta_urdf), robot_motors(robot)
    rng = np.random.default_rng(3)
    q, v, current = rng.uniform(-1, 1, robot.n), rng.uniform(-1, 1, robot.n), rng.uniform(-1, 1, robot.n)
    voltage, tau_d = rng.uniform(-5, 5, robot.n), rng.uniform(-0.1, 0.1, robot.n)
    rk4 = ElectromechanicalRK4(plant, motors, 2e-4)
    rk4.reset(q, v, current)
    current0 = current.copy()
    for i in range(200):
        d = tau_d if i % 2 else None
        q, v, current = textbook_electromechanical_rk4(plant, motors, q, v, current, voltage, d, 2e-4)
        rk4.step(voltage, d)
        assert identical(rk4.q, q) and identical(rk4.v, v) and identical(rk4.current, current)
    assert np.all(np.isfinite(current)) and np.abs(current - current0).min() > 1e-3  # the current changed


# -- sensors ---------------------------------------------------------------------------

SENSOR_CASES = [
    ({}, ("q", "dq", "tau", "current")),
    (
        {
            "position_noise": 1e-3,
            "quantization": 1e-4,
            "velocity": {"kind": "moving_average", "window": 5},
            "torque_noise": 0.1,
        },
        ("q", "dq"),
    ),
    ({"position_noise": 1e-4, "velocity": "finite_difference", "current_noise": 0.01}, ("q", "dq", "tau", "current")),
    ({"velocity_noise": 0.02, "current_noise": 0.05, "quantization": 1e-3}, ("q", "current")),
]


@pytest.mark.parametrize("settings, measures", SENSOR_CASES)
def test_sensors_equal_a_direct_computation_bitwise(settings, measures):
    spec, n = SensorSpec(dt=0.002, **settings), 3
    fast = Sensors(spec, n, np.random.default_rng(7), motors=True, measures=measures)
    plain = TextbookSensors(spec, n, np.random.default_rng(7), True, measures)
    rng = np.random.default_rng(8)
    q0, dq0 = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
    fast.reset(q0, dq0)
    plain.reset(q0, dq0)
    for _ in range(40):
        q, dq, tau, current = (rng.uniform(-1, 1, n) for _ in range(4))
        m = fast.measure(q, dq, tau, current)
        qm, dqm, taum, im = plain.measure(q, dq, tau, current)
        assert identical(m.q, qm) and identical(m.dq, dqm) and identical(m.tau, taum) and identical(m.current, im)


# -- the closed loop -------------------------------------------------------------------


def test_closed_loop_equals_the_textbook_loop_bitwise(write_spec):
    """planar2 with noise, quantisation, moving-average velocity, four disturbances, saturating limits, 2 substeps."""
    spec = small_spec(
        seed=11,
        trajectory={"kind": "sinusoid", "amplitude": [0.8, 0.6], "omega": [1.5, 2.0], "duration": 0.3},
        initial={"q_offset": [0.05, -0.05]},
        disturbance=[
            {"kind": "sinusoid", "amplitude": [3.0, 1.0], "omega": 5.0},
            {"kind": "random", "std": 2.0, "bandwidth": 10.0},
            {"kind": "error_polynomial", "coefficients": [0.5, 20.0], "argument": "state"},
            {"kind": "constant", "value": [0.5, -0.3]},
        ],
        sensors={
            "dt": 0.002,
            "position_noise": 1e-4,
            "quantization": 1e-5,
            "torque_noise": 0.2,
            "velocity": {"kind": "moving_average", "window": 5},
        },
        actuators={"torque_limit": [150.0, 40.0]},
        simulation={"substeps": 2},
    )
    exp = build_experiment(load_spec(write_spec(spec)))
    fast = run_simulate(exp, exp.make_controller(0))
    plain = textbook_closed_loop(exp, exp.make_controller(0))
    assert 0 < fast["saturated"].sum() < fast["saturated"].size  # the limits act, part of the time
    for name, series in plain.items():
        assert identical(fast[name], series), name


def test_ideal_sensor_loop_with_friction_equals_the_textbook_loop_bitwise(write_spec):
    """ur5 (its torque limits), viscous friction and armature in plant and nominal, ideal sensors, no disturbance."""
    friction = {"viscous": [0.5, 1.0], "armature": [0.2, 0.3]}
    spec = small_spec(
        robot="ur5",
        uncertainty={"scale": 0.1, "friction": friction},
        plant="random",
        trajectory={"kind": "sinusoid", "amplitude": 0.3, "omega": 1.0, "duration": 0.2},
    )
    exp = build_experiment(load_spec(write_spec(spec)))
    assert exp.plant.has_friction and exp.nominal.has_friction
    fast = run_simulate(exp, exp.make_controller(0))
    for name, series in textbook_closed_loop(exp, exp.make_controller(0)).items():
        assert identical(fast[name], series), name


@pytest.mark.parametrize(
    "controller",
    [
        {"kind": "rled_adaptive_backstepping", "k1": 4.0, "gamma1": 20, "gamma2": 2, "gamma3": 5},
        {"kind": "computed_torque", "kp": 400, "kd": 40, "current_loop": {"kp": 20.0, "ki": 100.0}},
    ],
)
def test_motor_closed_loop_equals_the_textbook_loop_bitwise(write_spec, controller):
    """rled1 with d₁, d₂, current noise, 3 substeps and a voltage limit that acts (seed 004 Sec. IV, 0.2 s)."""
    spec = {
        "name": "rled",
        "seed": 5,
        "robot": "rled1",
        "nominal": "center",
        "plant": "upper",
        "trajectory": {"kind": "sinusoid", "offset": 1.0, "amplitude": 1.0, "omega": 1.0, "duration": 0.2},
        "initial": {"q_offset": 0.3},
        "disturbance": {"kind": "sinusoid", "amplitude": 0.05, "omega": 3.0},
        "voltage_disturbance": {"kind": "sinusoid", "amplitude": 0.5, "omega": 7.0},
        "sensors": {"dt": 0.001, "current_noise": 0.01, "position_noise": 1e-5},
        "simulation": {"substeps": 3},
        "controller": controller,
    }
    exp = build_experiment(load_spec(write_spec(spec)))
    fast = run_simulate(exp, exp.make_controller(0))
    plain = textbook_motor_closed_loop(exp, exp.make_controller(0))
    assert fast["saturated"].any()  # the 24 V limit acts
    for name, series in plain.items():
        assert identical(fast[name], series), name


def test_logged_true_perturbation_equals_the_matrix_form():
    """w = P_plant − P_nominal − d, P = M q̈_a + C q̇_a + g + f (seed 001 eq. (23)), to rounding."""
    exp = build_experiment(load_spec(ROOT / "experiments" / "giusti_ia_pb_vs_benchmarks.yaml"))
    assert exp.plant.has_friction
    n, rng = exp.robot.n, np.random.default_rng(4)
    point = [rng.uniform(-1, 1, n) for _ in range(4)]
    controller = SimpleNamespace(
        perturbation_lower=-np.ones(n), perturbation_upper=np.ones(n), perturbation_point=lambda: tuple(point)
    )
    buffers = {f"perturbation/{part}": np.zeros((3, n)) for part in ("true", "lower", "upper")}
    log = _BoundLog(exp, controller, buffers)
    d = rng.uniform(-0.5, 0.5, n)
    for k in range(3):
        point = [rng.uniform(-2, 2, n) for _ in range(4)]
        log(k, d)
        p_plant = exp.plant.passivity_inverse_dynamics(*point)
        expected = p_plant - exp.nominal.passivity_inverse_dynamics(*point) - d
        assert np.abs(buffers["perturbation/true"][k] - expected).max() <= 1e-12 * np.abs(p_plant).max()
        assert np.abs(expected).max() > 1e-3  # plant and nominal differ
    assert identical(buffers["perturbation/upper"], np.ones((3, n)))


# -- controllers and the regressor -----------------------------------------------------


def test_computed_torque_equals_its_formula_bitwise(write_spec):
    friction = {"viscous": [0.5, 1.0], "coulomb": [0.1, 0.3]}
    spec = small_spec(
        robot="ur5",
        uncertainty={"scale": 0.1, "friction": friction},
        trajectory={"kind": "sinusoid", "amplitude": 0.3, "omega": 1.0, "duration": 0.1},
        controller={"kind": "computed_torque", "kp": [400, 300, 200, 100, 100, 50], "kd": 40},
    )
    exp = build_experiment(load_spec(write_spec(spec)))
    controller, nominal = exp.make_controller(0), exp.nominal
    controller.reset()
    kp, kd = controller.kp, controller.kd
    rng = np.random.default_rng(5)
    for _ in range(20):
        q, dq, qd, dqd, ddqd = (rng.uniform(-1, 1, exp.robot.n) for _ in range(5))
        out = controller.step(0.0, Measurement(q, dq, np.zeros(exp.robot.n)), ReferenceSample(qd, dqd, ddqd, ddqd))
        y = kp * (qd - q)
        y += kd * (dqd - dq)
        y += ddqd
        expected = pin.rnea(nominal.model, nominal.data, q, dq, y) + nominal.friction(dq)
        assert identical(out.command, expected) and identical(out.signals["e"], qd - q)


def test_regressor_equals_its_column_layout_bitwise():
    robot = load_robot("ur5")
    regressor, n, nb = robot.regressor(), robot.n, robot.n_body_params
    diag = np.arange(n)
    for q, v, a in np.random.default_rng(6).uniform(-2, 2, (10, 3, n)):
        expected = np.zeros((n, robot.n_params))
        expected[:, :nb] = pin.computeJointTorqueRegressor(regressor.model, regressor.data, q, v, a)
        expected[diag, nb + diag] = a
        expected[diag, nb + n + diag] = v
        expected[diag, nb + 2 * n + diag] = np.tanh(v / robot.coulomb_velocity_scale)
        assert identical(regressor(q, v, a), expected)


class TextbookBackstepping:
    """Seed 004 §III-A as written in robctl/controllers/rled_adaptive_backstepping.py's docstring, plainly.

    Uses the controller's constants (gains, G, θ0, bounds, observer coefficients, regressor)
    and keeps its own state.
    """

    def __init__(self, c):
        self.c = c
        self.started = False
        self.delta, self.theta_t, self.theta_e = np.zeros(c.G.shape[1]), c.inv_kt0.copy(), c.theta_e0.copy()
        self.eta, self.x1_prev = None, None

    def observer(self, x1):
        o = self.c.observer
        if self.eta is None:
            self.eta = (o.p - o.k0) * x1
        else:
            self.eta = o.a * self.eta + (o.b_prev * self.x1_prev + o.b_new * x1)
        self.x1_prev = x1.copy()
        return o.k0 * x1 + self.eta

    def step(self, meas, ref):
        c, n = self.c, self.c.n
        x1 = meas.q - ref.q
        x2h = self.observer(x1)
        Yf = c.regressor(ref.q, ref.dq, ref.ddq).copy()
        Yd, y0 = Yf @ c.G, Yf @ c.theta0
        h = 1e-6
        Yp = c.regressor(ref.q + h * ref.dq, ref.dq + h * ref.ddq, ref.ddq + h * ref.dddq).copy()
        Ym = c.regressor(ref.q - h * ref.dq, ref.dq - h * ref.ddq, ref.ddq - h * ref.dddq)
        dY = (Yp - Ym) / (2.0 * h)
        dYd, dy0 = dY @ c.G, dY @ c.theta0
        g1, g2 = c.gamma1, c.gamma2
        psi_m = 2.0 * g1 * (Yd.T @ x1)
        if not self.started:
            self.delta = self.delta + psi_m
            self.theta_t = self.theta_t + 2.0 * g2 * x1 * y0
            self.started = True
        delta = self.delta - psi_m
        if c.params.projection:
            delta = np.clip(delta, *c.delta_bounds)
            self.delta = delta + psi_m
        w = y0 + Yd @ delta
        psi_t = 2.0 * g2 * x1 * w
        theta_t = self.theta_t - psi_t
        free = np.ones(n, dtype=bool)
        if c.params.projection:
            free = (theta_t > c.theta_t_bounds[0]) & (theta_t < c.theta_t_bounds[1])
            theta_t = np.clip(theta_t, *c.theta_t_bounds)
            self.theta_t = theta_t + psi_t
        current_des = theta_t * w - c.k1 * x2h
        x3 = meas.current - current_des
        dw = dy0 + dYd @ delta + Yd @ (-g1 * (Yd.T @ x2h))
        di_des = np.where(free, -g2 * x2h * w, 0.0) * w + theta_t * dw
        y_e = np.concatenate([meas.current, ref.dq - c.p * x1, di_des])
        th = self.theta_e
        v = th[:n] * y_e[:n] + (th[n : 2 * n] * y_e[n : 2 * n] + th[2 * n :] * y_e[2 * n :]) - c.k2 * x3
        signals = {
            "e": -x1,
            "dq_hat": x2h - c.p * x1 + ref.dq,
            "current_des": current_des,
            "current_error": x3,
            "theta_hat": c.G @ delta + c.theta0,
            "inv_torque_constant_hat": theta_t,
            "electrical_hat": th.copy(),
        }
        dt = c.ctx.dt
        self.delta = self.delta + dt * g1 * (2.0 * (dYd.T @ x1) - 2.0 * (Yd.T @ (c.p * x1)) + Yd.T @ x2h)
        self.theta_t = self.theta_t + dt * g2 * ((x2h - 2.0 * c.p * x1) * w + 2.0 * x1 * dw)
        self.theta_e = th - dt * c.gamma3 * y_e * np.tile(x3, 3)
        if c.params.projection:
            self.theta_e = np.clip(self.theta_e, *c.theta_e_bounds)
        return v, signals


@pytest.mark.parametrize("projection, gammas", [(True, (1e3, 10.0, [100.0, 10.0, 1.0])), (False, (1.0, 0.1, 0.1))])
def test_rled_adaptive_backstepping_equals_its_formulas(write_spec, tmp_path, projection, gammas):
    """Two joints, k > 1 generators; with projection, gains that drive estimates onto the bounds.

    Bitwise except the matrix-vector products (numpy's dot and matmul may sum in another order):
    1e-12 of the signal's scale.
    """
    spec = {
        "name": "rled2",
        "seed": 2,
        "robot": str(motor_planar2(tmp_path)),
        "nominal": "center",
        "plant": "upper",
        "trajectory": {"kind": "sinusoid", "amplitude": [0.6, 0.4], "omega": [2.0, 3.0], "duration": 0.3},
        "sensors": {"dt": 0.001, "current_noise": 0.01},
        "controller": {
            "kind": "rled_adaptive_backstepping",
            "p": 10,
            "k0": 200,
            "k1": 0.5,
            "k2": 5,
            "gamma1": gammas[0],
            "gamma2": gammas[1],
            "gamma3": gammas[2],
            "projection": projection,
        },
    }
    exp = build_experiment(load_spec(write_spec(spec)))
    controller = exp.make_controller(0)
    assert exp.robot.n == 2 and controller.G.shape[1] > 2
    logged = run_simulate(exp, controller)
    plain = TextbookBackstepping(controller)
    ref = exp.reference
    for k in range(exp.n_samples):
        meas = Measurement(logged["q_meas"][k], logged["dq_meas"][k], logged["tau_meas"][k], logged["current_meas"][k])
        v, signals = plain.step(meas, ReferenceSample(ref.q[k], ref.dq[k], ref.ddq[k], ref.dddq[k]))
        assert np.abs(logged["voltage_command"][k] - v).max() <= 1e-12 * max(np.abs(v).max(), 1.0)
        for name, value in signals.items():
            got = logged[f"controller/{name}"][k]
            assert np.abs(got - value).max() <= 1e-12 * max(np.abs(value).max(), 1.0), name
    if projection:  # the projection acted: some estimate sits on a bound
        hat = logged["controller/electrical_hat"]
        assert np.any(np.isclose(hat, controller.theta_e_bounds[0]) | np.isclose(hat, controller.theta_e_bounds[1]))
