"""The bundled robots (robots/*.urdf + *.yaml) and their parameter layout.

Checks that the three URDFs load, that robctl's regressor (with armature and
friction columns) reproduces the plant's inverse dynamics, that ABA inverts
RNEA, that planar2 is Spong's two-link arm (seed 002_116e717fbd0db67c.txt,
Sec. 6), that the DH-built URDFs reproduce their DH forward kinematics, and
that every body is physically consistent with the published masses.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from robctl.robots import N_BODY_PARAMS, Regressor, load_robot

ROBOTS = {"planar2": 2, "puma560": 3, "ur5": 6}

# Published totals of the moving links, kg (see each sidecar's `source`).
PUBLISHED_MASS = {
    "planar2": 10.0 + 5.0,  # Spong: m1 + m2
    "puma560": 17.4 + 4.8 + 0.82 + 0.34 + 0.09 + 0.001,  # AKB links 2-6 + link-1 placeholder
    "ur5": 3.7 + 8.393 + 2.275 + 1.219 + 1.219 + 0.1879,  # urcontrol.conf
}

# Standard DH (d, a, alpha) per joint, as in the URDF headers.
PUMA_DH = [
    (0.0, 0.0, np.pi / 2),
    (0.0, 0.4318, 0.0),
    (0.15005, 0.0203, -np.pi / 2),
    (0.4318, 0.0, np.pi / 2),
    (0.0, 0.0, -np.pi / 2),
    (0.0, 0.0, 0.0),
]
UR5_DH = [
    (0.089159, 0.0, np.pi / 2),
    (0.0, -0.425, 0.0),
    (0.0, -0.39225, 0.0),
    (0.10915, 0.0, np.pi / 2),
    (0.09465, 0.0, -np.pi / 2),
    (0.0823, 0.0, 0.0),
]


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def robot(request):
    return load_robot(request.param)


def _random_state(rng, n):
    q = rng.uniform(-np.pi, np.pi, n)
    v = rng.normal(0.0, 1.0, n) * rng.choice([0.01, 1.0], n)  # both sides of tanh's knee
    a = rng.normal(0.0, 2.0, n)
    return q, v, a


def _theta_with_joint_terms(robot, rng):
    """theta_urdf with random non-zero armature, viscous and Coulomb terms."""
    theta = robot.theta_urdf.copy()
    for kind in ("armature", "viscous", "coulomb"):
        theta[robot.joint_param_slice(kind)] = rng.uniform(0.1, 2.0, robot.n)
    return theta


def _dh(theta, d, a, alpha):
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array(
        [[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0.0, sa, ca, d], [0.0, 0.0, 0.0, 1.0]]
    )


def _tool_pose(robot, q):
    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[model.getFrameId("tool")].homogeneous


# -- loading ---------------------------------------------------------------------


@pytest.mark.parametrize("name, n", sorted(ROBOTS.items()))
def test_robot_loads_with_dof(name, n):
    robot = load_robot(name)
    assert robot.n == n
    assert len(robot.bodies) == n
    assert robot.n_params == N_BODY_PARAMS * n + 3 * n
    assert robot.sidecar.description and "\n" not in robot.sidecar.description
    assert robot.sidecar.source
    assert robot.model.existFrame("tool")


def test_gravity_from_sidecar():
    assert np.allclose(load_robot("planar2").model.gravity.linear, [0.0, -9.81, 0.0])
    assert np.allclose(load_robot("puma560").model.gravity.linear, [0.0, 0.0, -9.81])
    assert np.allclose(load_robot("ur5").model.gravity.linear, [0.0, 0.0, -9.81])


def test_sidecar_joint_data():
    puma = load_robot("puma560")
    jm, gear = 200e-6, np.array([-62.6111, 107.815, -53.7063])  # toolbox Jm, G
    assert np.allclose(puma.theta_urdf[puma.joint_param_slice("armature")], jm * gear**2)
    assert np.all(np.isinf(puma.torque_limit))
    ur5 = load_robot("ur5")
    assert np.array_equal(ur5.torque_limit, [150, 150, 150, 28, 28, 28])
    planar2 = load_robot("planar2")
    assert not planar2.theta_urdf[planar2.n_body_params :].any()


# -- regressor and dynamics ----------------------------------------------------------


def test_regressor_times_theta_is_inverse_dynamics(robot):
    rng = np.random.default_rng(20240601 + robot.n)
    theta = _theta_with_joint_terms(robot, rng)
    # perturb the body parameters too: linearity must hold for any theta
    theta[: robot.n_body_params] *= 1.0 + 0.1 * rng.uniform(-1.0, 1.0, robot.n_body_params)
    dyn = robot.dynamics(theta)
    Y = Regressor(robot)
    for _ in range(20):
        q, v, a = _random_state(rng, robot.n)
        tau = dyn.inverse_dynamics(q, v, a)
        err = np.linalg.norm(Y(q, v, a) @ theta - tau)
        assert err <= 1e-9 * max(1.0, np.linalg.norm(tau))


def test_regressor_joint_columns(robot):
    """Armature, viscous and Coulomb columns are diag(a), diag(v), diag(tanh(v/v_s))."""
    rng = np.random.default_rng(7)
    q, v, a = _random_state(rng, robot.n)
    Y = Regressor(robot)(q, v, a)
    vs = robot.coulomb_velocity_scale
    for kind, expected in (("armature", a), ("viscous", v), ("coulomb", np.tanh(v / vs))):
        assert np.allclose(Y[:, robot.joint_param_slice(kind)], np.diag(expected), rtol=0, atol=1e-14)


def test_forward_dynamics_inverts_inverse_dynamics(robot):
    rng = np.random.default_rng(11 + robot.n)
    for theta in (robot.theta_urdf, _theta_with_joint_terms(robot, rng)):
        dyn = robot.dynamics(theta)
        for _ in range(20):
            q, v, a = _random_state(rng, robot.n)
            tau = dyn.inverse_dynamics(q, v, a)
            assert np.allclose(dyn.forward_dynamics(q, v, tau), a, rtol=1e-9, atol=1e-9)


# -- planar2 is Spong's arm ----------------------------------------------------------------

M1, M2, L1, LC1, LC2, G = 10.0, 5.0, 1.0, 0.5, 0.5, 9.81
I1, I2 = 10.0 / 12.0, 5.0 / 12.0


def test_planar2_matches_spong_closed_form():
    robot = load_robot("planar2")
    dyn = robot.dynamics(robot.theta_urdf)
    rng = np.random.default_rng(2)
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 2)
        v = rng.normal(0.0, 1.0, 2)
        c2 = np.cos(q[1])
        m11 = M1 * LC1**2 + M2 * (L1**2 + LC2**2 + 2 * L1 * LC2 * c2) + I1 + I2
        m12 = M2 * (LC2**2 + L1 * LC2 * c2) + I2
        m22 = M2 * LC2**2 + I2
        assert np.allclose(dyn.mass_matrix(q), [[m11, m12], [m12, m22]], rtol=0, atol=1e-12)
        g1 = (M1 * LC1 + M2 * L1) * G * np.cos(q[0]) + M2 * LC2 * G * np.cos(q[0] + q[1])
        g2 = M2 * LC2 * G * np.cos(q[0] + q[1])
        assert np.allclose(dyn.gravity(q), [g1, g2], rtol=0, atol=1e-12)
        # Coriolis/centrifugal: h = m2 l1 lc2 sin q2 (Spong & Vidyasagar)
        h = M2 * L1 * LC2 * np.sin(q[1])
        cv = [-h * (2 * v[0] * v[1] + v[1] ** 2), h * v[0] ** 2]
        assert np.allclose(dyn.nonlinear_effects(q, v) - dyn.gravity(q), cv, rtol=0, atol=1e-12)


def test_planar2_payload_at_tool_is_spong_loaded_arm():
    """A 5 kg point payload at `tool` gives m2' = 10, lc2' = 0.75, I2' = 5/12 + 0.625."""
    robot = load_robot("planar2")
    b = 5.0
    payload = pin.Inertia(b, robot.link_placement("tool").translation, np.zeros((3, 3)))
    theta = robot.theta_urdf.copy()
    theta[robot.body_slice("tool")] += payload.toDynamicParameters()
    m2, lc2 = M2 + b, (M2 * LC2 + b * L1) / (M2 + b)
    i2 = I2 + M2 * (lc2 - LC2) ** 2 + b * (L1 - lc2) ** 2
    assert (m2, lc2, i2) == pytest.approx((10.0, 0.75, 5.0 / 12.0 + 0.625))
    q = np.array([0.4, 0.9])
    c2 = np.cos(q[1])
    m11 = M1 * LC1**2 + m2 * (L1**2 + lc2**2 + 2 * L1 * lc2 * c2) + I1 + i2
    m12 = m2 * (lc2**2 + L1 * lc2 * c2) + i2
    m22 = m2 * lc2**2 + i2
    M = robot.dynamics(theta).mass_matrix(q)
    assert np.allclose(M, [[m11, m12], [m12, m22]], rtol=0, atol=1e-12)


def test_planar2_tool_at_tip():
    robot = load_robot("planar2")
    q = np.array([0.3, -1.1])
    tip = [np.cos(q[0]) + np.cos(q.sum()), np.sin(q[0]) + np.sin(q.sum()), 0.0]
    assert np.allclose(_tool_pose(robot, q)[:3, 3], tip, atol=1e-14)


# -- kinematics from DH --------------------------------------------------------------------


@pytest.mark.parametrize("name, table", [("puma560", PUMA_DH), ("ur5", UR5_DH)])
def test_tool_frame_matches_dh(name, table):
    robot = load_robot(name)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, robot.n)
        q_dh = np.concatenate([q, np.zeros(len(table) - robot.n)])  # PUMA wrist locked at 0
        T = np.eye(4)
        for qi, row in zip(q_dh, table):
            T = T @ _dh(qi, *row)
        assert np.allclose(_tool_pose(robot, q), T, atol=1e-12)


# -- physical consistency -----------------------------------------------------------------


def test_bodies_physically_consistent(robot):
    for body in robot.bodies:
        inertia = robot.model.inertias[body.joint_id]
        assert inertia.mass > 0, body
        eig = np.linalg.eigvalsh(inertia.inertia)  # about the CoM
        assert eig.min() > 0, body
        assert eig[0] + eig[1] > eig[2] * (1 + 1e-9), body  # strict triangle inequality


def test_total_mass_matches_published(robot):
    total = sum(robot.model.inertias[b.joint_id].mass for b in robot.bodies)
    assert total == pytest.approx(PUBLISHED_MASS[robot.name], rel=1e-12)


def test_puma_wrist_lumped_into_link3():
    robot = load_robot("puma560")
    link3 = robot.model.inertias[robot.bodies[2].joint_id]
    assert link3.mass == pytest.approx(4.8 + 0.82 + 0.34 + 0.09)
    assert robot.body_index("link6") == robot.body_index("tool") == 2


# -- bitwise: the bundled robots build the model and θ of the baseline checkout (without vendor URDF support) --

BUNDLED_MODEL_SHA256 = {  # computed with robctl at 270c063 (before vendor URDFs); see _model_digest
    "planar2": "929cc3f81309a8445b2b688a8bce0fb7",
    "puma560": "b56755eabf2131968244d7c917d2b0b3",
    "rled1": "44fae211ec0cbdb0106155010dc77c36",
    "ur5": "f6bacb069d15c2672f42c5246983f5ba",
}


def _model_digest(robot) -> str:
    """sha256 (32 hex) of θ, torque/velocity/position limits, joint placements, joint and parameter names."""
    import hashlib

    m, h = robot.model, hashlib.sha256()
    for values in (
        robot.theta_urdf,
        robot.torque_limit,
        robot.velocity_limit,
        m.lowerPositionLimit,
        m.upperPositionLimit,
    ):
        h.update(np.asarray(values).tobytes())
    for j in range(m.njoints):
        h.update(m.jointPlacements[j].homogeneous.tobytes())
    h.update("|".join(robot.joint_names + robot.param_names).encode())
    return h.hexdigest()[:32]


@pytest.mark.parametrize("name", sorted(BUNDLED_MODEL_SHA256))
def test_bundled_robot_model_is_bitwise_unchanged(name):
    assert _model_digest(load_robot(name)) == BUNDLED_MODEL_SHA256[name]
