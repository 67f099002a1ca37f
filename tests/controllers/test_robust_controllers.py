"""The robust and adaptive controllers of seeds 000, 002, 003 (and the Slotine-Li baseline).

Per controller, on short horizons: exact nominal model → near-zero error;
vertex plant of the told set → bounded; plus the equations' pure functions
on hand-checkable cases, the soundness of the offline constants, the
adaptive estimates' bounds, and the CLI's refusal of a set violating seed
003's Assumption 1 (exit code 2).
"""

from __future__ import annotations

import numpy as np
import pytest

from robctl.controllers.hyperstable import (
    error_model,
    hyperstable_constants,
    lyapunov_solution,
    max_norm_affine,
    max_norm_affine_matrix,
    unit_vector_term,
)
from robctl.controllers.spong_robust import parameter_deviation_bound, spong_robust_term
from robctl.controllers.you_hall import bound_regressor, postcompensation
from robctl.disturbance import Disturbance, ErrorPolynomialDisturbance
from robctl.experiment import build_experiment
from robctl.runlog import read_run
from robctl.runner import run_loaded
from robctl.spec import load_spec
from robctl.uncertainty import ParameterZonotope
from tests.helpers import small_spec

HYPERSTABLE = {"kind": "hyperstable", "kp": 100, "kd": 20, "Q": [1000, 100000, 10, 100], "bound_samples": 40}
CONTROLLERS = {
    "spong_robust": {"kind": "spong_robust", "Lambda": 5.0, "K": 40.0, "epsilon": 0.05},
    "you_hall_known": {"kind": "you_hall", "adaptive": False, "c": [20.0, 50.0, 100.0]},
    "you_hall_adaptive": {"kind": "you_hall", "adaptive": True},
    "hyperstable": HYPERSTABLE,
    "slotine_li": {"kind": "slotine_li", "Lambda": 5.0, "K": 40.0, "gamma": 0.5},
}
SMALL_PAYLOAD = {"payload": {"link": "tool", "mass": [0.0, 0.5]}}  # c3 < 1 for hyperstable


def _run(write_spec, tmp_path, **overrides):
    """Run small_spec (planar2, 0.5 s at 1 kHz) with top-level overrides; one result per controller."""
    spec = small_spec(**overrides)
    if "controllers" in overrides:
        spec.pop("controller")
    return run_loaded(load_spec(write_spec(spec)), out_dir=tmp_path)


# -- closed loop -----------------------------------------------------------------------


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_exact_nominal_model_tracks_to_near_zero(name, write_spec, tmp_path):
    """Plant = nominal model: the robust terms stay (almost) idle and the error is O(dt)."""
    [result] = _run(
        write_spec, tmp_path, uncertainty=SMALL_PAYLOAD, plant="center", nominal="center", controller=CONTROLLERS[name]
    )
    assert result.status == "ok"
    # the discontinuous unit-vector term of seed 003 chatters at the sampling rate, O(ρ dt²);
    # seed 000's feedforward is evaluated on q_d, not q, and Slotine-Li adapts on the O(dt)
    # hold error, so both feed that error back a little
    limit = {"hyperstable": 1e-3, "spong_robust": 1e-4}.get(name, 3e-4)
    assert result.summary["max_error_rad"] < limit


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_vertex_plant_stays_bounded(name, write_spec, tmp_path):
    """Nominal at the centre, true plant at a vertex, started off the reference: bounded, small error."""
    uncertainty = SMALL_PAYLOAD if name == "hyperstable" else {"payload": {"link": "tool", "mass": [0.0, 5.0]}}
    [result] = _run(
        write_spec,
        tmp_path,
        uncertainty=uncertainty,
        plant="upper",
        nominal="center",
        initial={"q_offset": [0.05, -0.05]},
        controller=CONTROLLERS[name],
    )
    assert result.status == "ok"
    assert result.summary["max_error_rad"] < 0.1
    assert result.summary["final_error_rad"] < 0.05


def test_robust_terms_beat_the_wrong_model(write_spec, tmp_path):
    """Spong's robust term removes most of the error the mismatched model leaves (it can fail)."""
    base = dict(uncertainty={"payload": {"link": "tool", "mass": [0.0, 5.0]}}, plant="upper", nominal="lower")
    robust = dict(CONTROLLERS["spong_robust"], label="robust")
    plain = dict(robust, label="plain", rho_scale=1e-9)
    robust_run, plain_run = _run(write_spec, tmp_path, controllers=[robust, plain], **base)
    assert robust_run.summary["rms_error_rad"] < 0.5 * plain_run.summary["rms_error_rad"]


def test_you_hall_adaptive_estimates_stay_bounded(write_spec, tmp_path):
    """ĉ of eq. (5) stays finite, non-negative and under the σ-modification bound max(U_s‖e_s‖)/ω_s."""
    disturbance = {
        "kind": "error_polynomial",
        "coefficients": [5.0, 20.0, 200.0],
        "direction": [1, 1],
        "argument": "state",
    }
    controller = dict(CONTROLLERS["you_hall_adaptive"], P_s=[200.0, 50.0, 50.0], omega_s=2.0)
    [result] = _run(
        write_spec, tmp_path, plant="upper", nominal="lower", disturbance=disturbance, controller=controller
    )
    assert result.status == "ok"
    data = read_run(result.path, ["controller/c_hat", "controller/e_s", "q", "q_des", "dq", "dq_des"])
    c_hat = data.series["controller/c_hat"]
    assert np.all(np.isfinite(c_hat)) and np.all(c_hat >= 0)
    assert c_hat[-1, 0] > 0.01  # it did adapt
    z = np.hypot(
        np.linalg.norm(data.series["q"] - data.series["q_des"], axis=1),
        np.linalg.norm(data.series["dq"] - data.series["dq_des"], axis=1),
    )
    drive = np.linalg.norm(data.series["controller/e_s"], axis=1)[:, None] * z[:, None] ** np.arange(3)
    assert np.all(c_hat.max(axis=0) <= drive.max(axis=0) / 2.0 * (1 + 1e-9) + 1e-12)


def test_slotine_li_logs_estimates_and_projection_keeps_them_in_the_hull(write_spec, tmp_path):
    """θ̂ is logged (N, p); with projection it never leaves the told set's interval hull."""
    controller = dict(CONTROLLERS["slotine_li"], gamma=50.0, projection=True)
    spec_path = write_spec(small_spec(plant="upper", nominal="lower", controller=controller))
    [result] = run_loaded(load_spec(spec_path), out_dir=tmp_path)
    exp = build_experiment(load_spec(spec_path))
    Z = exp.uncertainty.parameters
    theta = read_run(result.path, ["controller/theta_hat"]).series["controller/theta_hat"]
    assert theta.shape[1] == exp.robot.n_params
    assert np.ptp(theta, axis=0).max() > 1e-3  # it adapted
    tol = 1e-12 * (1 + np.abs(Z.center))
    assert np.all(theta >= Z.center - Z.radius - tol) and np.all(theta <= Z.center + Z.radius + tol)


# -- seed 003: constants and refusal -----------------------------------------------------


def test_hyperstable_rejects_a_set_violating_assumption_1(cli, write_spec):
    """A 0-5 kg payload makes c3 = max‖D⁻¹D0 − I‖ ≈ 4.9 > 1: exit 2, naming the controller key."""
    spec = small_spec(
        uncertainty={"payload": {"link": "tool", "mass": [0.0, 5.0]}},
        controllers=[{"kind": "computed_torque"}, HYPERSTABLE],
    )
    spec.pop("controller")
    result = cli("run", write_spec(spec))
    assert result.exit_code == 2
    assert "controllers[1]" in result.stderr and "c3" in result.stderr
    assert "Traceback" not in result.stderr


def test_hyperstable_constants_are_sound_and_tight(write_spec):
    """The sound c3 bounds ‖D⁻¹D0 − I‖ on a dense sweep of the set, within 15 % of it."""
    loaded = load_spec(write_spec(small_spec(uncertainty=SMALL_PAYLOAD, nominal="center", controller=HYPERSTABLE)))
    exp = build_experiment(loaded)
    Z, robot, ref = exp.uncertainty.parameters, exp.robot, exp.reference
    c = hyperstable_constants(robot, exp.nominal.theta, exp.uncertainty, ref, 100.0, 40)
    D0 = exp.nominal
    worst = 0.0
    for i in np.linspace(0, len(exp.time) - 1, 40).astype(int):
        q = ref.q[i]
        for delta in np.linspace(-1, 1, 41):
            D = robot.dynamics(Z.point([delta])).mass_matrix(q)
            worst = max(worst, np.linalg.norm(np.linalg.solve(D, D0.mass_matrix(q)) - np.eye(2), 2))
    assert worst <= c.c3 <= 1.15 * worst
    assert c.c3_sampled <= c.c3 and min(c.c1, c.c2, c.c4) > 0


def test_hyperstable_without_uncertainty_has_zero_c3_and_tiny_c4(write_spec):
    """A point set at the nominal model: nothing to bound except rounding."""
    loaded = load_spec(write_spec(small_spec(uncertainty={}, plant="center", nominal="center", controller=HYPERSTABLE)))
    exp = build_experiment(loaded)
    c = hyperstable_constants(exp.robot, exp.nominal.theta, exp.uncertainty, exp.reference, 100.0, 20)
    assert c.c3 < 1e-12 and c.c4 < 1e-9 and c.c2 < 1e-9


def test_error_model_and_lyapunov_solution():
    """A = [[0, I], [−A0, −A1]], B = [0; I] (22); P solves PA + AᵀP = −Q (27) and is positive definite."""
    A, B = error_model(np.array([4.0, 9.0]), np.array([4.0, 6.0]))
    assert np.array_equal(A[2:, :2], -np.diag([4.0, 9.0])) and np.array_equal(B[2:], np.eye(2))
    Q = np.diag([1000.0, 100000.0, 10.0, 100.0])
    P = lyapunov_solution(A, Q)
    np.testing.assert_allclose(P @ A + A.T @ P, -Q, atol=1e-8 * np.abs(Q).max())
    assert np.all(np.linalg.eigvalsh(P) > 0)


def test_unit_vector_term():
    """‖u0‖ = (c1‖e‖ + c2‖e‖² + c4)/(1 − c3) along −v (31); linear inside a boundary layer."""
    out = np.zeros(2)
    v = np.array([3.0, 4.0])
    unit_vector_term(v, 2.0, (1.0, 0.5, 0.5, 2.0), 0.0, out)
    np.testing.assert_allclose(out, -(2.0 + 2.0 + 2.0) / 0.5 * v / 5.0)
    unit_vector_term(v, 2.0, (1.0, 0.5, 0.5, 2.0), 10.0, out)
    np.testing.assert_allclose(out, -12.0 * v / 10.0)
    unit_vector_term(np.zeros(2), 2.0, (1.0, 0.5, 0.5, 2.0), 0.0, out)
    assert np.array_equal(out, np.zeros(2))


def test_max_norm_affine_is_exact_for_few_and_sound_for_many_generators():
    """Vertex enumeration attains the maximum; the hull bound is above every sample."""
    rng = np.random.default_rng(4)
    c, G = rng.normal(size=3), rng.normal(size=(3, 4))
    samples = c + rng.uniform(-1, 1, (20000, 4)) @ G.T
    exact = max_norm_affine(c, G)
    assert np.linalg.norm(samples, axis=1).max() <= exact + 1e-12
    vertices = np.array(np.meshgrid(*[[-1, 1]] * 4)).reshape(4, -1).T
    assert np.isclose(exact, max(np.linalg.norm(c + G @ s) for s in vertices))
    G_many = rng.normal(size=(3, 14)) * 0.1
    signs = rng.choice([-1.0, 1.0], (5000, 14))
    assert np.linalg.norm(c + signs @ G_many.T, axis=1).max() <= max_norm_affine(c, G_many)
    A, B = rng.normal(size=(2, 2)), rng.normal(size=(2, 2, 12)) * 0.1
    mats = A + np.einsum("ijk,sk->sij", B, rng.choice([-1.0, 1.0], (2000, 12)))
    assert np.linalg.norm(mats, 2, axis=(1, 2)).max() <= max_norm_affine_matrix(A, B)


# -- seed 002: Spong ---------------------------------------------------------------------


def test_parameter_deviation_bound_vertices_and_triangle():
    """ρ: the exact vertex maximum for few generators, a sound larger bound for many."""
    rng = np.random.default_rng(7)
    center, theta0 = rng.normal(size=5), rng.normal(size=5)
    Z = ParameterZonotope(center, rng.normal(size=(5, 3)))
    rho, method = parameter_deviation_bound(Z, theta0)
    assert method == "vertices"
    assert np.isclose(rho, np.linalg.norm(Z.vertices() - theta0, axis=1).max())
    many = ParameterZonotope(center, rng.normal(size=(5, 20)) * 0.1)
    rho_many, method_many = parameter_deviation_bound(many, theta0)
    points = center + rng.choice([-1.0, 1.0], (4000, 20)) @ many.generators.T
    assert method_many == "triangle" and np.linalg.norm(points - theta0, axis=1).max() <= rho_many


def test_spong_robust_term_inside_and_outside_the_boundary_layer():
    """u_r = −ρ w/‖w‖ outside ε, −(ρ/ε) w inside (seed 002 eq. (11))."""
    out = np.zeros(2)
    np.testing.assert_allclose(spong_robust_term(np.array([3.0, 4.0]), 2.0, 1.0, out), [-1.2, -1.6])
    np.testing.assert_allclose(spong_robust_term(np.array([0.03, 0.04]), 2.0, 1.0, out), [-0.06, -0.08])


# -- seed 000: You & Hall -----------------------------------------------------------------


def test_postcompensation_and_bound_regressor():
    """T̂_n = −Φ²e_s/(‖e_s‖Φ + η) (6); U_s = [1, ‖z̄‖, ‖z̄‖²]; 0/0 → 0."""
    out = np.zeros(2)
    e_s = np.array([0.3, 0.4])
    np.testing.assert_allclose(postcompensation(e_s, 2.0, 0.1, out), -4.0 * e_s / (0.5 * 2.0 + 0.1))
    assert np.array_equal(postcompensation(np.zeros(2), 0.0, 0.0, out), np.zeros(2))
    np.testing.assert_allclose(bound_regressor(3.0, np.zeros(3)), [1.0, 3.0, 9.0])


def test_you_hall_non_adaptive_needs_coefficients(cli, write_spec):
    """adaptive: false without `c` is bad input (exit 2), pointing at the key."""
    result = cli("validate", write_spec(small_spec(controller={"kind": "you_hall", "adaptive": False})))
    assert result.exit_code == 2 and "controller.c" in result.stderr


def test_error_polynomial_state_argument_uses_the_extended_error():
    """[A4]: |T_u| = Σ b_i ‖[e; ė]‖^i with ``argument: state``; ‖e‖ alone by default."""
    signals = [
        ErrorPolynomialDisturbance(
            kind="error_polynomial", coefficients=[1.0, 2.0, 3.0], direction=[1.0, 0.0], argument=arg
        )
        for arg in ("state", "position")
    ]
    e, de = np.array([0.3, 0.0]), np.array([0.0, 0.4])
    state = Disturbance(signals[:1], 2, 1e-3, 10, np.random.default_rng(0))(0, 0.0, e, de).copy()
    position = Disturbance(signals[1:], 2, 1e-3, 10, np.random.default_rng(0))(0, 0.0, e, de).copy()
    np.testing.assert_allclose(state, [1 + 2 * 0.5 + 3 * 0.25, 0.0])
    np.testing.assert_allclose(position, [1 + 2 * 0.3 + 3 * 0.09, 0.0])
