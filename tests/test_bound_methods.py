"""The sampling method, inflation and the inertia eigenvalue range of robctl/bounds.py, each recomputed
from its documented definition with `law_reference` (Pinocchio on parameter vectors, no robctl regressor)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from robctl.bounds import BoundSettings, PerturbationBound, inertia_eigen_range
from tests.helpers import STATES, UNCERTAINTY, arrays, small_spec, spec_for
from tests.law_reference import Model, controller, step

SET = {
    "payload": {"link": "tool", "mass": [0.0, 5.0]},
    "friction": {"viscous": [0.1, 0.3]},
    "disturbance": {"bound": [0.5, 0.3], "center": [0.1, -0.2]},
}


def passivity_image(exp, deltas, beta, q, dq, dq_a, ddq_a):
    """Y(θ_s − θ0) for θ_s = c + β G δ_s (columns of ``deltas``), by Pinocchio per parameter vector."""
    Z = exp.uncertainty.parameters
    base = Model(exp.robot, exp.nominal.theta).passivity(q, dq, dq_a, ddq_a)
    return np.array(
        [Model(exp.robot, Z.center + beta * Z.generators @ d).passivity(q, dq, dq_a, ddq_a) - base for d in deltas.T]
    ).T


@pytest.mark.parametrize("samples, seed", [(7, 3), (40, 0)])
def test_sampling_bound_is_the_min_max_over_its_documented_draw(samples, seed):
    """`sampling`: min/max of Y(θ_s − θ0) over N coefficient vectors drawn once, uniform in δ
    (numpy default_rng(bound_seed)), plus the disturbance box added exactly; inside the exact hull."""
    gains = {"kind": "ia_pb", "variant": "guub", "bounds": "sampling", "bound_samples": samples, "bound_seed": seed}
    exp, ctrl = controller(spec_for(gains, uncertainty=SET))
    k = exp.uncertainty.parameters.k
    deltas = np.random.default_rng(seed).uniform(-1.0, 1.0, (k, samples))
    q, dq, qd, dqd, ddqd, _ = arrays(STATES[0])
    e, de = qd - q, dqd - dq
    dq_a, ddq_a = dqd + 15.0 * e, ddqd + 15.0 * de
    command = step(ctrl, 0.0, q, dq, qd, dqd, ddqd)
    image = passivity_image(exp, deltas, 1.0, q, dq, dq_a, ddq_a)
    d = exp.uncertainty.disturbance
    lower, upper = image.min(axis=1) - d.center - d.radius, image.max(axis=1) - d.center + d.radius
    np.testing.assert_allclose(ctrl.signals["perturbation_lower"], lower, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(ctrl.signals["perturbation_upper"], upper, rtol=1e-10, atol=1e-10)
    rho = np.linalg.norm(np.maximum(np.abs(lower), np.abs(upper)))  # eq. (25) of the sampled interval
    expected = Model(exp.robot, exp.nominal.theta).passivity(q, dq, dq_a, ddq_a) + (rho + 1.0) * (de + 15.0 * e)
    np.testing.assert_allclose(command, expected, rtol=1e-10, atol=1e-10)


def test_inflation_scales_generators_and_disturbance_radius_about_the_centre():
    """seed 001 §IV-D: β enlarges the told set about its centre, parameters and disturbance alike."""
    beta = 1.7
    exp, ctrl = controller(spec_for({"kind": "ia_pb", "variant": "guub", "inflate": beta}, uncertainty=SET))
    Z, d = exp.uncertainty.parameters, exp.uncertainty.disturbance
    q, dq, qd, dqd, ddqd, _ = arrays(STATES[1])
    e, de = qd - q, dqd - dq
    dq_a, ddq_a = dqd + 15.0 * e, ddqd + 15.0 * de
    step(ctrl, 0.0, q, dq, qd, dqd, ddqd)
    signs = np.array(list(itertools.product([-1.0, 1.0], repeat=Z.k))).T
    image = passivity_image(exp, signs, beta, q, dq, dq_a, ddq_a)
    np.testing.assert_allclose(
        ctrl.signals["perturbation_lower"], image.min(axis=1) - d.center - beta * d.radius, rtol=1e-10, atol=1e-10
    )
    np.testing.assert_allclose(
        ctrl.signals["perturbation_upper"], image.max(axis=1) - d.center + beta * d.radius, rtol=1e-10, atol=1e-10
    )


def test_an_unknown_bound_method_is_refused():
    exp, _ = controller(spec_for({"kind": "pd"}, uncertainty=SET))
    with pytest.raises(ValueError, match="unknown bound method 'hull'"):
        PerturbationBound(exp.robot, exp.uncertainty, exp.nominal.theta, "hull")


def test_inertia_eigen_range_is_the_extreme_eigenvalue_over_its_configurations_and_the_vertices():
    """(λm, λM) over 256 configurations drawn with default_rng(0) uniformly in the joint limits clipped
    to [−π, π]; for each, λmax (convex in δ) and λmin (concave) are extreme at vertices of the set."""
    exp, _ = controller(spec_for({"kind": "pd"}, uncertainty=UNCERTAINTY))
    robot, Z = exp.robot, exp.uncertainty.parameters
    lo = np.maximum(robot.model.lowerPositionLimit, -np.pi)
    hi = np.minimum(robot.model.upperPositionLimit, np.pi)
    qs = np.random.default_rng(0).uniform(lo, hi, (256, robot.n))
    models = [Model(robot, Z.center + Z.generators @ np.array(s)) for s in itertools.product([-1.0, 1.0], repeat=Z.k)]
    eig = np.array([[np.linalg.eigvalsh(m.M(q)) for m in models] for q in qs])
    lam_m, lam_M = inertia_eigen_range(robot, exp.uncertainty)
    assert lam_m == pytest.approx(eig[..., 0].min(), rel=1e-9)
    assert lam_M == pytest.approx(eig[..., -1].max(), rel=1e-9)


def test_ia_pb_nominal_law_keeps_known_joint_terms_the_set_does_not_vary():
    """seed 001 eq. (19) on puma560 (known armature, no friction uncertainty): M0 includes the armature
    even though the set varies only body parameters, so Y θ0 needs the armature columns."""
    spec = small_spec(
        robot="puma560",
        uncertainty={"scale": 0.1},
        nominal="center",
        plant="center",
        trajectory={"kind": "sinusoid", "amplitude": 0.3, "omega": 1.0, "duration": 0.1},
        controller={"kind": "ia_pb", "variant": "guub", "k_r": 10.0},
    )
    exp, ctrl = controller(spec)
    arm = exp.nominal.theta[exp.robot.joint_param_slice("armature")]
    assert np.any(arm > 0) and not np.any(
        exp.uncertainty.parameters.generators[exp.robot.joint_param_slice("armature")]
    )
    q, dq, qd, dqd = np.array([0.1, -0.4, 0.3]), np.array([0.2, 0.1, -0.3]), np.array([0.0, -0.3, 0.5]), np.zeros(3)
    ddqd = np.array([1.0, -2.0, 0.5])
    e, de = qd - q, dqd - dq
    dq_a, ddq_a, r = dqd + 10.0 * e, ddqd + 10.0 * de, de + 10.0 * e
    command = step(ctrl, 0.0, q, dq, qd, dqd, ddqd)
    rho = np.linalg.norm(
        np.maximum(np.abs(ctrl.signals["perturbation_lower"]), np.abs(ctrl.signals["perturbation_upper"]))
    )
    expected = Model(exp.robot, exp.nominal.theta).passivity(q, dq, dq_a, ddq_a) + (rho + 1.0) * r
    np.testing.assert_allclose(command, expected, rtol=1e-10, atol=1e-10)


def test_the_default_bound_method_is_the_exact_hull():
    exp, _ = controller(spec_for({"kind": "pd"}, uncertainty=SET))
    default = PerturbationBound(exp.robot, exp.uncertainty, exp.nominal.theta)
    exact = PerturbationBound(exp.robot, exp.uncertainty, exp.nominal.theta, "exact")
    q, dq, _, dqd, ddqd, _ = arrays(STATES[0])
    default.passivity(q, dq, dqd, ddqd)
    exact.passivity(q, dq, dqd, ddqd)
    assert default.method == "exact"
    np.testing.assert_array_equal(default.upper, exact.upper)


def test_the_bound_class_defaults_are_the_spec_defaults():
    """PerturbationBound used directly (the Python API) bounds exactly, and samples as a spec would."""
    exp, _ = controller(spec_for({"kind": "pd"}, uncertainty=SET))
    args = (exp.robot, exp.uncertainty, exp.nominal.theta)
    assert PerturbationBound(*args).method == "exact" and PerturbationBound(*args).inflate == 1.0
    sampled = PerturbationBound(*args, "sampling")
    fields = BoundSettings.model_fields
    spec_default = PerturbationBound(
        *args, "sampling", samples=fields["bound_samples"].default, seed=fields["bound_seed"].default
    )
    assert sampled.samples.shape[1] == 1000
    np.testing.assert_array_equal(sampled.samples, spec_default.samples)


@pytest.mark.parametrize("kind", ["ia_id", "ia_pb"])
@pytest.mark.parametrize("method", ["exact", "interval_rnea", "sampling"])
def test_a_bounding_controller_reports_the_method_it_bounds_with(kind, method):
    """The run summary's bound_method (and bound_guaranteed) come from the controller's."""
    _, ctrl = controller(spec_for({"kind": kind, "bounds": method, "bound_samples": 50}, uncertainty=SET))
    assert ctrl.tags.theory.bound_method == method == ctrl.bound.method
