"""The true plant's factory and the plant-only effects of ``unmodelled:`` (robctl.plant): physics tests."""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest
import yaml

from robctl.errors import SpecError
from robctl.experiment import build_experiment
from robctl.integrators import RK4
from robctl.plant import ElasticPlant, RigidPlant, Unmodelled, build_plant, plant_substeps, resolve_unmodelled
from robctl.plant.elastic import ElasticJoints
from robctl.plant.friction import PlantFriction
from robctl.plant.spec import UnmodelledSpec
from robctl.plant.wrappers import ActuatorLag
from robctl.robots import Dynamics, Robot, load_robot
from robctl.runlog import read_run
from robctl.runner import run_loaded
from robctl.spec import load_spec
from tests.helpers import ROOT, motor_planar2, small_spec

HANGING = np.array([-math.pi / 2, 0.0])  # planar2 (gravity −y) at rest: g(q) = 0 to rounding


@pytest.fixture(scope="module")
def planar2() -> Dynamics:
    robot = load_robot("planar2")
    return Dynamics(robot, robot.theta_urdf)


@pytest.fixture(scope="module")
def planar2_no_gravity(tmp_path_factory) -> Dynamics:
    folder = tmp_path_factory.mktemp("nogravity")
    shutil.copy(ROOT / "robots" / "planar2.urdf", folder / "flat2.urdf")
    side = yaml.safe_load((ROOT / "robots" / "planar2.yaml").read_text())
    side["gravity"] = [0.0, 0.0, 0.0]
    (folder / "flat2.yaml").write_text(yaml.safe_dump(side))
    robot = load_robot(str(folder / "flat2.urdf"))
    return Dynamics(robot, robot.theta_urdf)


def _torques(n_steps: int, n: int = 2) -> np.ndarray:
    """A deterministic, varying torque sequence (N·m) with a step at the start."""
    t = np.arange(n_steps)[:, None] * 1e-3
    return 2.0 + np.sin(np.array([3.0, 5.0])[:n] * t) * np.array([1.5, 0.7])[:n]


def _run(plant, q0, torques, d=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """States (q, v, sensed q) after each substep of ``plant`` under the torque rows."""
    plant.reset(q0, np.zeros_like(q0))
    qs, vs, sensed = [], [], []
    for tau in torques:
        plant.step(tau, d)
        qs.append(plant.q.copy())
        vs.append(plant.v.copy())
        sensed.append(plant.q_sensed.copy())
    return np.array(qs), np.array(vs), np.array(sensed)


# -- the factory: no section, no change --------------------------------------------------------


def test_without_a_section_the_plant_is_todays_rk4_bit_for_bit(planar2):
    """build_plant(plant, h) steps exactly like robctl.integrators.RK4 under τ + d (added once)."""
    h, torques, d = 1e-3, _torques(300), np.array([0.3, -0.2])
    plant = build_plant(planar2, h)
    assert isinstance(plant, RigidPlant)
    q, v, sensed = _run(plant, np.array([0.2, 0.1]), torques, d)
    rk4 = RK4(planar2, h)
    rk4.reset(np.array([0.2, 0.1]), np.zeros(2))
    for k, tau in enumerate(torques):
        rk4.step(tau + d)
        assert np.array_equal(rk4.q, q[k]) and np.array_equal(rk4.v, v[k])
    assert np.array_equal(sensed, q)


def test_an_empty_section_adds_nothing(planar2):
    assert resolve_unmodelled(UnmodelledSpec(), planar2.robot, 1e-3) is None
    assert resolve_unmodelled(UnmodelledSpec(delay={"actuation": 0.0, "sensing": 0.0}), planar2.robot, 1e-3) is None


def test_an_empty_section_runs_bitwise_like_none(write_spec, tmp_path):
    """A whole closed-loop run with ``unmodelled: {}`` equals the run without the section, bitwise."""
    runs = {}
    for name, extra in (("plain", {}), ("empty", {"unmodelled": {}})):
        [result] = run_loaded(load_spec(write_spec(small_spec(**extra), f"{name}.yaml")), out_dir=tmp_path / name)
        runs[name] = read_run(result.path, series=["q", "dq", "tau"]).series
    for key in ("q", "dq", "tau"):
        assert np.array_equal(runs["plain"][key], runs["empty"][key])


def test_the_section_acts_on_the_plant_only(write_spec):
    """Nominal model, uncertainty set and controller context are those of the spec without the section."""
    base = build_experiment(load_spec(write_spec(small_spec(), "a.yaml")))
    spec = small_spec(unmodelled={"delay": {"actuation": 0.002}, "elastic": {"stiffness": 2e3, "motor_inertia": 0.05}})
    exp = build_experiment(load_spec(write_spec(spec, "b.yaml")))
    assert exp.unmodelled is not None and exp.unmodelled.actuation_steps == 2
    assert np.array_equal(exp.nominal.theta, base.nominal.theta)
    assert np.array_equal(exp.plant.theta, base.plant.theta)
    assert np.array_equal(exp.controller_context().nominal.theta, base.controller_context().nominal.theta)
    assert np.array_equal(exp.uncertainty.parameters.center, base.uncertainty.parameters.center)


def test_a_closed_loop_run_with_every_effect_tracks_and_differs(write_spec, tmp_path):
    """Computed torque on planar2 with delay, lag, friction and elastic joints: runs, tracks, differs."""
    plain = small_spec(plant="center")
    spec = small_spec(
        plant="center",
        unmodelled={
            "delay": {"actuation": 0.001, "sensing": 0.001},
            "actuator_bandwidth": 200.0,
            "friction": {
                "coulomb": 0.2,
                "stribeck": {"torque": 0.1, "velocity": 0.05},
                "viscous": 0.05,
                "smoothing_velocity": 0.05,
            },
            "elastic": {"stiffness": 5e3, "damping": 5.0, "motor_inertia": 0.05},
        },
    )
    [a] = run_loaded(load_spec(write_spec(plain, "plain.yaml")), out_dir=tmp_path / "a")
    [b] = run_loaded(load_spec(write_spec(spec, "full.yaml")), out_dir=tmp_path / "b")
    assert a.status == b.status == "ok"
    assert b.summary["max_error_rad"] < 0.2
    assert b.summary["max_error_rad"] > 2 * a.summary["max_error_rad"]


# -- delay -------------------------------------------------------------------------------------


def test_actuation_delay_shifts_the_response_exactly(planar2):
    """Delayed by m substeps, the run is the undelayed run shifted by m substeps (to rounding)."""
    h, m = 1e-3, 4
    torques = _torques(400)
    q_ref, v_ref, _ = _run(build_plant(planar2, h), HANGING, torques)
    delayed = build_plant(planar2, h, Unmodelled("pinocchio", h, actuation_steps=m))
    q_del, v_del, _ = _run(delayed, HANGING, torques)
    assert np.abs(q_del[:m] - HANGING).max() < 1e-12  # zero torque before t = 0: at rest
    assert np.abs(q_del[m:] - q_ref[:-m]).max() < 1e-12
    assert np.abs(v_del[m:] - v_ref[:-m]).max() < 1e-12
    assert np.abs(q_ref[m:] - q_ref[:-m]).max() > 1e-3  # the shift is visible: the test can fail


def test_sensing_delay_reads_the_state_of_m_substeps_ago(planar2):
    h, m = 1e-3, 3
    plant = build_plant(planar2, h, Unmodelled("pinocchio", h, sensing_steps=m))
    q, _, sensed = _run(plant, HANGING, _torques(50))
    assert np.array_equal(sensed[m:], q[:-m])
    assert np.array_equal(sensed[:m], np.tile(HANGING, (m, 1)))


def test_a_delay_that_is_not_whole_substeps_is_refused_naming_the_key(write_spec):
    spec = small_spec(unmodelled={"delay": {"sensing": 0.0015}}, simulation={"substeps": 1})
    with pytest.raises(SpecError) as err:
        build_experiment(load_spec(write_spec(spec)))
    assert err.value.path == "unmodelled.delay.sensing" and err.value.line is not None
    ok = small_spec(unmodelled={"delay": {"sensing": 0.0015}}, simulation={"substeps": 2})
    assert build_experiment(load_spec(write_spec(ok, "ok.yaml"))).unmodelled.sensing_steps == 3


def test_without_explicit_substeps_the_delays_are_made_whole(write_spec):
    """dt = 1 ms: 1.5 ms needs h = 0.5 ms; with elastic joints (15 substeps for the spring) 1.2 ms needs 20."""
    exp = build_experiment(load_spec(write_spec(small_spec(unmodelled={"delay": {"actuation": 0.0015}}))))
    assert exp.substeps == 2 and exp.unmodelled.actuation_steps == 3
    section = {"delay": {"actuation": 0.0012}, "elastic": {"stiffness": 2e5, "motor_inertia": 0.01}}
    exp = build_experiment(load_spec(write_spec(small_spec(unmodelled=section), "b.yaml")))
    assert exp.substeps >= 9 and exp.substeps % 5 == 0 and exp.unmodelled.actuation_steps == exp.substeps * 6 // 5


# -- actuator bandwidth --------------------------------------------------------------------------


class _Recorder:
    """A plant that records the torque it is given (for the wrappers)."""

    def __init__(self, n: int, h: float) -> None:
        self.h, self.q, self.v = h, np.zeros(n), np.zeros(n)
        self.q_sensed, self.v_sensed = self.q, self.v
        self.applied: list[np.ndarray] = []

    def reset(self, q0, dq0) -> None:
        self.applied.clear()

    def step(self, tau, d=None) -> None:
        self.applied.append(tau.copy())


def test_actuator_lag_is_the_exact_first_order_response():
    """Constant command: the held torques integrate to ∫τ_c(1 − e^{−ωt}) dt and the state to τ_c(1 − e^{−ωt})."""
    h, f_c, tau_c, steps = 1e-3, np.array([20.0, 80.0]), np.array([3.0, -2.0]), 100
    lag = ActuatorLag(_Recorder(2, h), f_c)
    lag.reset(np.zeros(2), np.zeros(2))
    for _ in range(steps):
        lag.step(tau_c)
    omega, t = 2 * np.pi * f_c, steps * h
    impulse = np.sum(lag.inner.applied, axis=0) * h
    assert np.allclose(impulse, tau_c * (t - (1 - np.exp(-omega * t)) / omega), rtol=1e-12, atol=0)
    assert np.allclose(lag.state, tau_c * (1 - np.exp(-omega * t)), rtol=1e-12, atol=0)
    assert abs(lag.inner.applied[0][0]) < abs(tau_c[0]) / 2  # it lags: the test can fail


# -- friction ------------------------------------------------------------------------------------

FRICTION = PlantFriction(
    coulomb=np.array([1.0, 0.6]),
    stribeck_torque=np.array([0.5, 0.3]),
    stribeck_velocity=np.array([0.1, 0.1]),
    viscous=np.array([0.1, 0.1]),
    smoothing_velocity=1e-3,
)


def test_friction_holds_a_joint_below_breakaway_within_the_creep(planar2_no_gravity):
    """Below f_c + f_s (and above f_c: stiction by the Stribeck peak) the joints creep at ≤ v_ε·atanh(τ/τ_b)."""
    h = 1e-4
    plant = build_plant(planar2_no_gravity, h, Unmodelled("pinocchio", h, friction=FRICTION))
    ratio = 0.9
    tau = ratio * FRICTION.breakaway
    assert np.all(tau > FRICTION.coulomb)
    q, v, _ = _run(plant, np.zeros(2), np.tile(tau, (10000, 1)))  # 1 s
    creep = FRICTION.smoothing_velocity * math.atanh(ratio)
    assert np.abs(v).max() < 1.1 * creep
    assert np.abs(q[-1]).max() < 1.1 * creep * 1.0


@pytest.mark.parametrize("joint", [0, 1])
def test_friction_lets_a_joint_go_above_breakaway(planar2_no_gravity, joint):
    """1.5 × break-away on one joint (none on the other): it breaks away and slides on (1 s)."""
    h = 1e-4
    plant = build_plant(planar2_no_gravity, h, Unmodelled("pinocchio", h, friction=FRICTION))
    tau = np.zeros(2)
    tau[joint] = 1.5 * FRICTION.breakaway[joint]
    q, v, _ = _run(plant, np.zeros(2), np.tile(tau, (10000, 1)))
    assert abs(v[-1, joint]) > 20 * FRICTION.smoothing_velocity
    assert abs(q[-1, joint]) > 0.005  # the creep bound below break-away is 1.5e-3 rad/s × 1 s


def test_the_friction_substep_is_chosen_or_checked(write_spec, planar2):
    section = UnmodelledSpec(friction={"coulomb": 1.0, "smoothing_velocity": 1e-3})
    substeps = plant_substeps(section, planar2, HANGING, 1e-3, 1, given=False)
    assert substeps > 1  # 1 ms would be unstable for a 1e-3 rad/s smoothing
    spec = small_spec(unmodelled={"friction": {"coulomb": 1.0, "smoothing_velocity": 1e-3}}, simulation={"substeps": 1})
    with pytest.raises(SpecError) as err:
        build_experiment(load_spec(write_spec(spec)))
    assert err.value.path == "simulation.substeps" and "at least" in err.value.message


# -- elastic joints ------------------------------------------------------------------------------


def test_the_elastic_plant_converges_to_the_rigid_one_as_stiffness_grows(planar2):
    """max |q_elastic − q_rigid| over 0.5 s falls monotonically over K = 1e3, 1e4, 1e5 N·m/rad.

    The rigid reference has armature + B (the motor inertia behind a rigid spring).
    """
    h, B = 1e-4, np.array([0.05, 0.03])
    theta = planar2.theta.copy()
    theta[planar2.robot.joint_param_slice("armature")] += B
    rigid = RigidPlant(Dynamics(planar2.robot, theta), h)
    torques = np.repeat(_torques(500), 10, axis=0) * 0.3  # 0.5 s at h = 0.1 ms
    q0 = HANGING + np.array([0.3, -0.2])
    q_rigid, _, _ = _run(rigid, q0, torques)
    errors = []
    for K in (1e3, 1e4, 1e5):
        elastic = ElasticPlant(planar2, ElasticJoints(np.full(2, K), np.full(2, 2.0), B), h)
        q_el, _, _ = _run(elastic, q0, torques)
        errors.append(np.abs(q_el - q_rigid).max())
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 2e-3 and errors[0] > 5 * errors[2]


def test_an_elastic_plant_can_measure_the_motor_side(planar2):
    h = 1e-4
    joints = ElasticJoints(np.full(2, 1e3), np.zeros(2), np.full(2, 0.05), measure="motor")
    plant = ElasticPlant(planar2, joints, h)
    _, _, sensed = _run(plant, HANGING + 0.3, _torques(50))
    assert np.array_equal(sensed[-1], plant.theta) and not np.allclose(plant.theta, plant.q, atol=1e-6)


def test_the_elastic_substep_is_chosen_or_refused(write_spec):
    section = {"elastic": {"stiffness": 1e5, "motor_inertia": 0.01}}  # √(K/B) = 3162 rad/s
    exp = build_experiment(load_spec(write_spec(small_spec(unmodelled=section), "auto.yaml")))
    assert exp.substeps >= math.ceil(1e-3 * math.sqrt(1e7) / 0.5)
    with pytest.raises(SpecError) as err:
        build_experiment(load_spec(write_spec(small_spec(unmodelled=section, simulation={"substeps": 1}))))
    assert err.value.path == "simulation.substeps"


# -- refusals ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "section, key",
    [
        ({"delay": {"actuation": -0.001}}, "unmodelled.delay.actuation"),
        ({"actuator_bandwidth": 0.0}, "unmodelled.actuator_bandwidth"),
        ({"elastic": {"stiffness": 1e3}}, "unmodelled.elastic.motor_inertia"),
        ({"friction": {"coulomb": [1.0, 2.0, 3.0]}}, "unmodelled.friction.coulomb"),
        ({"friction": {"stribeck": {"torque": 1.0, "velocity": 0.0}}}, "unmodelled.friction.stribeck.velocity"),
        ({"frictoin": {}}, "unmodelled.frictoin"),
        ({"engine": "bullet"}, "unmodelled.engine"),
    ],
)
def test_bad_sections_are_refused_naming_the_key(write_spec, section, key):
    with pytest.raises(SpecError) as err:
        build_experiment(load_spec(write_spec(small_spec(unmodelled=section))))
    assert key in str(err.value)


def test_a_motor_driven_robot_refuses_the_section(write_spec, tmp_path):
    urdf = motor_planar2(tmp_path)
    spec = small_spec(
        robot=str(urdf),
        uncertainty=None,
        plant="center",
        unmodelled={"delay": {"actuation": 0.001}},
        controller={"kind": "pd", "kp": 10.0, "kd": 1.0},
    )
    with pytest.raises(SpecError) as err:
        build_experiment(load_spec(write_spec(spec)))
    assert err.value.path == "unmodelled"


# -- MuJoCo --------------------------------------------------------------------------------------


def _mujoco_or_skip():
    return pytest.importorskip(
        "mujoco", reason="mujoco is not installed (optional extra robctl[mujoco]; CI installs it)"
    )


UR5_HANGING = {
    "name": "ur5_xcheck",
    "seed": 1,
    "robot": "ur5",
    "plant": "center",
    "nominal": "center",
    "trajectory": {
        "kind": "sinusoid",
        "offset": [0.0, math.pi / 2, 0.0, 0.0, 0.0, 0.0],
        "amplitude": [0.4, 0.3, 0.3, 0.3, 0.3, 0.3],
        "omega": [1.0, 1.3, 1.6, 1.9, 2.2, 2.5],
        "duration": 5.0,
    },
    "sensors": {"dt": 0.001},
    "controller": {"kind": "computed_torque", "kp": 100, "kd": 20},
}


def _replay(plant, exp, tau: np.ndarray) -> np.ndarray:
    """q (N, n) of ``plant`` under the logged torques, held over each sample (open loop)."""
    plant.reset(exp.q0, exp.dq0)
    qs = np.zeros((len(tau), exp.robot.n))
    for k, row in enumerate(tau):
        qs[k] = plant.q
        for _ in range(exp.substeps):
            plant.step(row)
    return qs


def test_mujoco_and_pinocchio_agree_under_the_same_logged_torques_on_ur5(write_spec, tmp_path):
    """MuJoCo's plant replays a robctl run's torques to within 1e-6 rad of Pinocchio's over 5 s.

    Open-loop replay amplifies rounding-level differences (the accelerations agree to ~1e-14
    relative) at the rate of the arm's unstable modes: about the hanging configuration the arm
    is a stable pendulum, so what is compared is the two models, not the chaos of an inverted arm.
    """
    _mujoco_or_skip()
    from robctl.plant.mujoco_engine import MujocoPlant

    loaded = load_spec(write_spec(UR5_HANGING))
    [result] = run_loaded(loaded, out_dir=tmp_path)
    tau = read_run(result.path, series=["tau"]).series["tau"]
    exp = build_experiment(loaded)
    h = exp.dt / exp.substeps
    q_pin = _replay(RigidPlant(exp.plant, h), exp, tau)
    q_mj = _replay(MujocoPlant(exp.plant, h), exp, tau)
    assert np.ptp(q_pin, axis=0).min() > 0.1  # the arm moved
    assert np.abs(q_mj - q_pin).max() < 1e-6


def test_mujoco_with_the_plants_theta_and_joint_terms(write_spec):
    """θ's masses, armature, damping land on MuJoCo's bodies/dofs; the joint order is mapped by name."""
    mujoco = _mujoco_or_skip()
    from robctl.plant.mujoco_engine import MujocoPlant

    robot = load_robot("ur5")
    theta = robot.theta_urdf.copy()
    theta[robot.joint_param_slice("armature")] = 0.01
    theta[robot.joint_param_slice("viscous")] = 0.5
    theta[robot.body_slice("forearm_link")][0] *= 2.0  # mass only: a point-mass change at the lever
    plant = Dynamics(robot, theta)
    mj = MujocoPlant(plant, 1e-3)
    rng = np.random.default_rng(0)
    for _ in range(3):
        q, v, tau = rng.normal(size=6), rng.normal(size=6), 5 * rng.normal(size=6)
        mj.data.qpos[mj._qpos], mj.data.qvel[mj._dof], mj.data.qfrc_applied[mj._dof] = q, v, tau
        mujoco.mj_forward(mj.model, mj.data)
        a = plant.forward_dynamics(q, v, tau)
        assert np.allclose(mj.data.qacc[mj._dof], a, rtol=1e-9, atol=1e-9 * np.abs(a).max())


PANDA_STABLE = [0.0, 1.6, -0.18, -2.77, 2.75, 0.35, -0.86]
"""A panda configuration (rad) inside the URDF limits (by more than the 0.1 rad amplitude) where gravity is a
restoring stiffness: every eigenvalue of M⁻¹ ∂g/∂q but joint 1's (vertical axis, neutral) is positive, above 2 s⁻²
along the whole sinusoid. Found by a search of the joint box; the "ready" pose (0, −0.785, 0, −2.356, 0, 1.571,
0.785) has four negative ones (an inverted arm held up by the replayed torques)."""


def _panda_or_skip() -> Robot:
    from robctl.robot_collection import collection_dir

    if collection_dir() is None:
        pytest.skip("example-robot-data is not installed (robctl[robots])")
    try:
        return load_robot("example-robot-data:panda")
    except SpecError as err:
        pytest.skip(f"this robctl cannot load example-robot-data:panda: {err}")


def test_mujoco_and_pinocchio_accelerations_agree_on_panda():
    """The model mapping on the panda (fingers locked, hand and TCP merged): qacc at random states to 1e-9 relative.

    This is the direct check of the mapping (the two engines' forward dynamics agree to ~1e-14 relative);
    the replay below checks it along a motion.
    """
    mujoco = _mujoco_or_skip()
    from robctl.plant.mujoco_engine import MujocoPlant

    robot = _panda_or_skip()
    plant = Dynamics(robot, robot.theta_urdf)
    mj = MujocoPlant(plant, 1e-3)
    assert mj.model.nv == robot.n == 7  # the fingers are fixed, as in Pinocchio's reduced model
    rng = np.random.default_rng(0)
    for _ in range(5):
        q, v, tau = rng.normal(size=7), rng.normal(size=7), 5 * rng.normal(size=7)
        mj.data.qpos[mj._qpos], mj.data.qvel[mj._dof], mj.data.qfrc_applied[mj._dof] = q, v, tau
        mujoco.mj_forward(mj.model, mj.data)
        a = plant.forward_dynamics(q, v, tau)
        assert np.allclose(mj.data.qacc[mj._dof], a, rtol=1e-9, atol=1e-9 * np.abs(a).max())


def _gravity_stiffness_modes(plant: Dynamics, q: np.ndarray) -> np.ndarray:
    """Eigenvalues (s⁻², ascending) of M(q)⁻¹ ∂g/∂q: all ≥ 0 where gravity alone holds the arm near q."""
    import pinocchio as pin

    data = plant.model.createData()
    stiffness = pin.computeGeneralizedGravityDerivatives(plant.model, data, q)
    mass = pin.crba(plant.model, data, q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    inv_chol = np.linalg.inv(np.linalg.cholesky(mass))
    return np.linalg.eigvalsh(inv_chol @ (0.5 * (stiffness + stiffness.T)) @ inv_chol.T)


def test_mujoco_and_pinocchio_agree_on_panda(write_spec, tmp_path):
    """The ur5 replay on the panda of Pinocchio's collection (fingers locked): within 1e-6 rad over 5 s.

    The motion is about `PANDA_STABLE`, where gravity restores every joint but the vertical first one.
    About the "ready" pose the arm is inverted: open loop, the logged torques hold it on an unstable
    trajectory, and a difference of one rounding (the accelerations agree to ~1e-14 relative, the test
    above) grows by e^(6 t/s) to 7e-4 rad at 5 s, exactly as Pinocchio's own plant does from q0 + 1e-15 rad,
    so that replay compares the chaos, not the models. About `PANDA_STABLE` the two agree to ~1e-14 rad.
    """
    _mujoco_or_skip()
    from robctl.plant.mujoco_engine import MujocoPlant

    _panda_or_skip()
    spec = dict(
        UR5_HANGING,
        name="panda_xcheck",
        robot="example-robot-data:panda",
        trajectory=dict(
            UR5_HANGING["trajectory"], offset=PANDA_STABLE, amplitude=0.1, omega=[1.0, 1.3, 1.6, 1.9, 2.2, 2.5, 2.8]
        ),
    )
    loaded = load_spec(write_spec(spec))
    exp = build_experiment(loaded)
    assert _gravity_stiffness_modes(exp.plant, np.array(PANDA_STABLE))[1] > 1.0  # joint 1's is 0
    [result] = run_loaded(loaded, out_dir=tmp_path)
    tau = read_run(result.path, series=["tau"]).series["tau"]
    h = exp.dt / exp.substeps
    q_pin = _replay(RigidPlant(exp.plant, h), exp, tau)
    q_mj = _replay(MujocoPlant(exp.plant, h), exp, tau)
    assert np.ptp(q_pin, axis=0).min() > 0.1  # the arm moved
    assert np.abs(q_mj - q_pin).max() < 1e-6


def test_a_closed_loop_run_on_mujoco_with_delay_tracks_like_pinocchio(write_spec, tmp_path):
    """engine: mujoco through the spec, with an actuation delay wrapped around it: within 1e-6 rad of Pinocchio."""
    _mujoco_or_skip()
    spec = dict(UR5_HANGING, trajectory=dict(UR5_HANGING["trajectory"], duration=1.0))
    runs = {}
    for engine in ("pinocchio", "mujoco"):
        data = dict(spec, unmodelled={"engine": engine, "delay": {"actuation": 0.002}})
        [result] = run_loaded(load_spec(write_spec(data, f"{engine}.yaml")), out_dir=tmp_path / engine)
        assert result.status == "ok"
        runs[engine] = read_run(result.path, series=["q"]).series["q"]
    assert np.abs(runs["mujoco"] - runs["pinocchio"]).max() < 1e-6


def test_mujoco_refuses_what_is_a_pinocchio_plant(write_spec):
    for section, key in (
        ({"engine": "mujoco", "elastic": {"stiffness": 1e3, "motor_inertia": 0.1}}, "unmodelled.elastic"),
        ({"engine": "mujoco", "friction": {"coulomb": 0.1}}, "unmodelled.friction"),
    ):
        with pytest.raises(SpecError) as err:
            build_experiment(load_spec(write_spec(small_spec(unmodelled=section))))
        assert err.value.path == key


def test_mujoco_locks_a_joint_the_pinocchio_model_does_not_move():
    """A moving URDF joint outside Pinocchio's joints is fixed at its locked value (the reduced model)."""
    mujoco = _mujoco_or_skip()
    import pinocchio as pin

    from robctl.plant.mujoco_engine import dynamics_urdf

    path = ROOT / "robots" / "planar2.urdf"
    model = mujoco.MjModel.from_xml_string(dynamics_urdf(path.read_text(), ["joint1"], {"joint2": 0.3}))
    assert model.nq == 1
    data = mujoco.MjData(model)
    full = pin.buildModelFromUrdf(str(path))
    full.gravity.linear = np.array([0.0, -9.81, 0.0])
    model.opt.gravity[:] = full.gravity.linear
    reduced = pin.buildReducedModel(full, [full.getJointId("joint2")], np.array([0.0, 0.3]))
    data.qpos[0] = 0.2
    mujoco.mj_forward(model, data)
    g = pin.computeGeneralizedGravity(reduced, reduced.createData(), np.array([0.2]))
    assert np.allclose(data.qfrc_bias, g, rtol=1e-10) and abs(g[0]) > 1.0


def test_runs_with_different_unmodelled_dynamics_are_different_plants(write_spec, tmp_path):
    """The plant hash (compare's identity check) and /plant attributes see the section; an empty section is no section."""
    import h5py

    hashes = {}
    for name, extra in (
        ("plain", {}),
        ("empty", {"unmodelled": {}}),
        ("delayed", {"unmodelled": {"delay": {"actuation": 0.001}}}),
    ):
        [result] = run_loaded(load_spec(write_spec(small_spec(**extra), f"{name}.yaml")), out_dir=tmp_path / name)
        with h5py.File(result.path) as f:
            hashes[name] = f.attrs["plant_sha256"]
            assert ("unmodelled_json" in f["plant"].attrs) == (name == "delayed")
    assert hashes["plain"] == hashes["empty"] != hashes["delayed"]


def test_validate_names_the_key_and_line_of_a_bad_section(cli, write_spec):
    """Bad input in ``unmodelled:``: exit 2 and one line naming file, line and key; no traceback."""
    text = (
        yaml.safe_dump(small_spec(simulation={"substeps": 1}), sort_keys=False)
        + "unmodelled:\n  delay: {actuation: 0.0015}\n"
    )
    path = write_spec(text)
    result = cli("validate", path)
    assert result.exit_code == 2
    line = len(text.splitlines())
    assert f"spec.yaml:{line}: unmodelled.delay.actuation: delay 0.0015 s is not a whole number" in result.stderr
    assert "Traceback" not in result.stderr
