"""Perturbation bounds (robctl.bounds): passivity regressor, exact hull, interval RNEA, sampling."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from robctl.bounds import IntervalRNEA, PassivityRegressor, PerturbationBound, inertia_eigen_range, passivity_torque
from robctl.robots import load_robot
from robctl.uncertainty import UncertaintySpec, build_uncertainty

ROBOTS = ["planar2", "puma560", "ur5"]


def _set(robot, **spec):
    """A set with every kind of generator: ±10 % scale, payload, friction, armature, disturbance."""
    base = {
        "scale": 0.1,
        "friction": {"viscous": [0.1, 0.5], "coulomb": [0.0, 0.3], "armature": [0.0, 0.05]},
        "payload": {"link": robot.bodies[-1].link_name, "mass": [0.0, 2.0]},
        "disturbance": {"bound": 0.2, "center": 0.05},
    }
    base.update(spec)
    return build_uncertainty(UncertaintySpec.model_validate(base), robot)


def _point(rng, n):
    return rng.normal(size=n), rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)


@pytest.mark.parametrize("name", ROBOTS)
def test_pinocchio_coriolis_matrix_is_the_christoffel_one(name):
    """C(q, v) w = C(q, w) v, C(q, v) v = rnea(q, v, 0) − g, and C equals the Christoffel symbols of M."""
    robot = load_robot(name)
    model, data, n = robot.model, robot.model.createData(), robot.n
    rng = np.random.default_rng(0)
    q, v, w = rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)
    Cv = pin.computeCoriolisMatrix(model, data, q, v).copy()
    Cw = pin.computeCoriolisMatrix(model, data, q, w).copy()
    np.testing.assert_allclose(Cv @ w, Cw @ v, atol=1e-12)
    h = pin.rnea(model, data, q, v, np.zeros(n)) - pin.computeGeneralizedGravity(model, data, q)
    np.testing.assert_allclose(Cv @ v, h, atol=1e-12)

    def mass(qq):
        M = pin.crba(model, data, qq)
        return np.triu(M) + np.triu(M, 1).T

    eps = 1e-6
    dM = np.array([(mass(q + eps * e) - mass(q - eps * e)) / (2 * eps) for e in np.eye(n)])  # dM[k] = ∂M/∂q_k
    christoffel = 0.5 * (np.einsum("kij,k->ij", dM, v) + np.einsum("jik,k->ij", dM, v) - np.einsum("ijk,k->ij", dM, v))
    np.testing.assert_allclose(Cv, christoffel, atol=1e-7 * max(1.0, np.abs(Cv).max()))


@pytest.mark.parametrize("name", ROBOTS)
def test_passivity_regressor_matches_pinocchio(name):
    """Y θ = M a_a + C(q, v) v_a + g + f(v) (computeCoriolisMatrix), = rnea + f at v_a = v."""
    robot = load_robot(name)
    uset = _set(robot)
    rng = np.random.default_rng(1)
    reg = PassivityRegressor(robot)
    for _ in range(5):
        theta = uset.parameters.point(rng.uniform(-1, 1, uset.parameters.k))
        dyn = robot.dynamics(theta)
        q, v, v_a, a_a = _point(rng, robot.n)
        scale = 1.0 + np.abs(dyn.inverse_dynamics(q, v, a_a)).max()
        np.testing.assert_allclose(
            reg(q, v, v_a, a_a) @ theta, dyn.passivity_inverse_dynamics(q, v, v_a, a_a), atol=1e-12 * scale
        )
        np.testing.assert_allclose(reg(q, v, v, a_a) @ theta, dyn.inverse_dynamics(q, v, a_a), atol=1e-12 * scale)
        np.testing.assert_allclose(
            reg.inverse_dynamics(q, v, a_a) @ theta, dyn.inverse_dynamics(q, v, a_a), atol=1e-12 * scale
        )
        out = passivity_torque(dyn.model, dyn.data, q, v, v_a, a_a, np.zeros(robot.n), np.zeros((robot.n, 4)))
        np.testing.assert_allclose(
            out + dyn.friction(v), dyn.passivity_inverse_dynamics(q, v, v_a, a_a), atol=1e-12 * scale
        )


def test_exact_bound_is_the_hull_over_all_vertices():
    """Small set (k = 11 generators, 2^11 vertices, disturbance-box corners): equal to 1e-9."""
    robot = load_robot("planar2")
    uset = _set(robot, scale=None, links={"link1": {"mass": [0.8, 1.4]}})
    Z = uset.parameters
    assert 8 <= Z.k <= 12
    rng = np.random.default_rng(2)
    theta0 = Z.point(rng.uniform(-1, 1, Z.k))
    nominal = robot.dynamics(theta0)
    bound = PerturbationBound(robot, uset, theta0, "exact")
    plants = [robot.dynamics(theta) for theta in Z.vertices()]
    d_lo = uset.disturbance.center - uset.disturbance.radius
    d_hi = uset.disturbance.center + uset.disturbance.radius
    for _ in range(5):
        q, v, v_a, a_a = _point(rng, robot.n)
        w0 = np.array([p.passivity_inverse_dynamics(q, v, v_a, a_a) for p in plants])
        w0 -= nominal.passivity_inverse_dynamics(q, v, v_a, a_a)
        bound.passivity(q, v, v_a, a_a)
        np.testing.assert_allclose(bound.lower, w0.min(axis=0) - d_hi, atol=1e-9)
        np.testing.assert_allclose(bound.upper, w0.max(axis=0) - d_lo, atol=1e-9)
        np.testing.assert_allclose(bound.rho, np.maximum(np.abs(bound.lower), np.abs(bound.upper)), atol=1e-12)


@pytest.mark.parametrize("name", ["puma560", "ur5"])
def test_exact_bound_contains_random_samples(name):
    """10^4 random (θ, d) of the set, perturbation inside [lower, upper] at random points."""
    robot = load_robot(name)
    uset = _set(robot)
    Z, box = uset.parameters, uset.disturbance
    rng = np.random.default_rng(3)
    theta0 = Z.center * 0.97
    thetas = Z.center[:, None] + Z.generators @ rng.uniform(-1, 1, (Z.k, 10_000))
    d = box.center[:, None] + box.radius[:, None] * rng.uniform(-1, 1, (robot.n, 10_000))
    bound = PerturbationBound(robot, uset, theta0, "exact")
    reg = PassivityRegressor(robot)
    for _ in range(3):
        point = _point(rng, robot.n)
        w = reg(*point) @ (thetas - theta0[:, None]) - d
        bound.passivity(*point)
        assert np.all(w >= bound.lower[:, None] - 1e-9) and np.all(w <= bound.upper[:, None] + 1e-9)


@pytest.mark.parametrize("name", ROBOTS)
def test_interval_rnea_contains_exact_and_sampling_is_inside_exact(name):
    robot = load_robot(name)
    uset = _set(robot)
    rng = np.random.default_rng(4)
    theta0 = uset.parameters.point(rng.uniform(-1, 1, uset.parameters.k))
    bounds = {m: PerturbationBound(robot, uset, theta0, m, samples=500) for m in ("exact", "interval_rnea", "sampling")}
    wider = False
    for _ in range(10):
        q, v, v_a, a_a = _point(rng, robot.n)
        for b in bounds.values():
            b.passivity(q, v, v_a, a_a)
        ex, ia, sa = bounds["exact"], bounds["interval_rnea"], bounds["sampling"]
        tol = 1e-9 * (1 + np.abs(ex.upper).max())
        assert np.all(ia.lower <= ex.lower + tol) and np.all(ia.upper >= ex.upper - tol)
        np.testing.assert_allclose(ia.center, ex.center, atol=tol)  # only the radius differs
        assert np.all(sa.lower >= ex.lower - tol) and np.all(sa.upper <= ex.upper + tol)
        wider |= bool(np.any(ia.radius > ex.radius * 1.01))
        for b in bounds.values():  # the IA-ID form
            b.inverse_dynamics(q, v, a_a)
        assert np.all(ia.lower <= ex.lower + tol) and np.all(ia.upper >= ex.upper - tol)
        assert np.all(sa.lower >= ex.lower - tol) and np.all(sa.upper <= ex.upper + tol)
    assert wider  # interval RNEA really over-approximates (box hull and wrapping)


def test_interval_rnea_with_a_point_box_is_the_torque_difference():
    robot = load_robot("ur5")
    rng = np.random.default_rng(5)
    uset = _set(robot)
    theta, theta0 = (uset.parameters.point(rng.uniform(-1, 1, uset.parameters.k)) for _ in range(2))
    ianea = IntervalRNEA(robot, theta - theta0, np.zeros(robot.n_params))
    q, v, v_a, a_a = _point(rng, robot.n)
    center, radius = ianea(q, v, v_a, a_a)
    expected = robot.dynamics(theta).passivity_inverse_dynamics(q, v, v_a, a_a) - robot.dynamics(
        theta0
    ).passivity_inverse_dynamics(q, v, v_a, a_a)
    np.testing.assert_allclose(center, expected, atol=1e-10)
    assert np.all(radius == 0)


def test_inflate_scales_the_exact_radius_and_keeps_the_center():
    robot = load_robot("puma560")
    uset = _set(robot)
    theta0 = uset.parameters.center
    one = PerturbationBound(robot, uset, theta0, "exact")
    two = PerturbationBound(robot, uset, theta0, "exact", inflate=2.0)
    point = _point(np.random.default_rng(6), robot.n)
    one.passivity(*point)
    two.passivity(*point)
    np.testing.assert_allclose(two.center, one.center, atol=1e-12)
    np.testing.assert_allclose(two.radius, 2 * one.radius, rtol=1e-12)


def test_inertia_eigen_range_brackets_sampled_mass_matrices():
    robot = load_robot("puma560")
    uset = _set(robot)
    lam_m, lam_M = inertia_eigen_range(robot, uset, n_configurations=64)
    rng = np.random.default_rng(7)
    eig = []
    for _ in range(200):
        dyn = robot.dynamics(uset.parameters.point(rng.uniform(-1, 1, uset.parameters.k)))
        eig.append(np.linalg.eigvalsh(dyn.mass_matrix(rng.uniform(-np.pi, np.pi, robot.n))))
    eig = np.array(eig)
    assert 0 < lam_m <= eig.min() * 1.05 and lam_M >= eig.max() * 0.95


@pytest.mark.parametrize("form", ["passivity", "inverse_dynamics"])
def test_the_regressor_of_a_one_joint_robot(form):
    """rled1 has one joint, whose Pinocchio regressor eigenpy returns as (10,), not (1, 10)."""
    robot = load_robot("rled1")
    theta = robot.theta_urdf.copy()
    theta[robot.n_body_params :] = [0.02, 0.3, 0.1]  # armature, viscous, Coulomb
    reg = PassivityRegressor(robot)
    q, v, v_a, a_a = np.array([0.4]), np.array([-0.7]), np.array([0.3]), np.array([1.1])
    if form == "passivity":
        Y, expected = reg(q, v, v_a, a_a), robot.dynamics(theta).passivity_inverse_dynamics(q, v, v_a, a_a)
    else:
        Y, expected = reg.inverse_dynamics(q, v, a_a), robot.dynamics(theta).inverse_dynamics(q, v, a_a)
    assert Y.shape == (1, robot.n_params)
    np.testing.assert_allclose(Y @ theta, expected, rtol=1e-12, atol=1e-12)


AXES_URDF = """<robot name="axes">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0.05 0.1 0.2"/><mass value="2.0"/>
    <inertia ixx="0.05" ixy="0.004" ixz="-0.003" iyy="0.06" iyz="0.002" izz="0.04"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.2 -0.05 0.03"/><mass value="1.5"/>
    <inertia ixx="0.03" ixy="-0.002" ixz="0.001" iyy="0.02" iyz="0.003" izz="0.025"/></inertial></link>
  <link name="l3"><inertial><origin xyz="-0.04 0.15 0.1"/><mass value="1.0"/>
    <inertia ixx="0.02" ixy="0.001" ixz="0.002" iyy="0.015" iyz="-0.001" izz="0.018"/></inertial></link>
  <link name="l4"><inertial><origin xyz="0.03 0.02 -0.05"/><mass value="0.7"/>
    <inertia ixx="0.01" ixy="0.0" ixz="0.001" iyy="0.012" iyz="0.0" izz="0.009"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="1 0 0"/>
    <origin xyz="0 0 0.1" rpy="0.1 0.2 0.3"/><limit effort="100" velocity="5" lower="-3" upper="3"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><axis xyz="0 1 0"/>
    <origin xyz="0.1 0.2 0.3" rpy="-0.2 0.4 0.1"/><limit effort="100" velocity="5" lower="-3" upper="3"/></joint>
  <joint name="j3" type="prismatic"><parent link="l2"/><child link="l3"/><axis xyz="0.6 0 0.8"/>
    <origin xyz="0.3 -0.1 0.05" rpy="0.3 -0.1 0.2"/><limit effort="100" velocity="1" lower="-1" upper="1"/></joint>
  <joint name="j4" type="revolute"><parent link="l3"/><child link="l4"/><axis xyz="0 0.6 0.8"/>
    <origin xyz="0.05 0.1 0.2" rpy="0.5 0.1 -0.3"/><limit effort="100" velocity="5" lower="-3" upper="3"/></joint>
</robot>
"""


def test_interval_rnea_on_joints_about_every_axis_and_a_prismatic_one(tmp_path):
    """Joints about x, y, an unaligned axis and along one: point box = the torque difference, and
    the interval contains 2000 sampled perturbations of a ±10 % set."""
    path = tmp_path / "axes.urdf"
    path.write_text(AXES_URDF)
    robot = load_robot(str(path))
    uset = build_uncertainty(UncertaintySpec.model_validate({"scale": 0.1}), robot)
    rng = np.random.default_rng(8)
    Z = uset.parameters
    theta, theta0 = (Z.point(rng.uniform(-1, 1, Z.k)) for _ in range(2))
    q, v, v_a, a_a = _point(rng, robot.n)
    center, radius = IntervalRNEA(robot, theta - theta0, np.zeros(robot.n_params))(q, v, v_a, a_a)
    expected = robot.dynamics(theta).passivity_inverse_dynamics(q, v, v_a, a_a) - robot.dynamics(
        theta0
    ).passivity_inverse_dynamics(q, v, v_a, a_a)
    np.testing.assert_allclose(center, expected, atol=1e-10)
    assert np.all(radius == 0)
    bound = PerturbationBound(robot, uset, theta0, "interval_rnea")
    bound.passivity(q, v, v_a, a_a)
    thetas = Z.center[:, None] + Z.generators @ rng.uniform(-1, 1, (Z.k, 2000))
    w = PassivityRegressor(robot)(q, v, v_a, a_a) @ (thetas - theta0[:, None])
    assert np.all(w >= bound.lower[:, None] - 1e-9) and np.all(w <= bound.upper[:, None] + 1e-9)
