"""What the controllers refuse (exit-2 errors naming the key) and the constants they report,
recomputed independently: the parts of each controller other than its printed law."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from robctl.controllers.base import BoundingController
from robctl.errors import SpecError
from tests.helpers import STATES, arrays, close, spec_for
from tests.law_reference import controller, error_matrix, lyapunov, step

SMALL = {"payload": {"link": "tool", "mass": [0.0, 0.3]}}
UNCERTAINTY_WIDE = {"payload": {"link": "tool", "mass": [0.0, 5.0]}}  # α_cr 4.9 with M0 = M(q, θ0)


def refused(ctrl: dict, match: str, path: str, uncertainty_override: dict | None = None) -> None:
    with pytest.raises(SpecError) as err:
        controller(spec_for(ctrl, nominal="center", uncertainty=uncertainty_override or SMALL))
    # the whole message (a validator may add the offending value), not a part of it
    assert re.fullmatch(match + r"( \(got [^)]*\))?", err.value.message), err.value.message
    assert err.value.path == path, err.value.path


@pytest.mark.parametrize("kind", ["ia_id", "classical_robust"])
def test_lyapunov_weights_two_n_values_or_two_blocks(kind):
    """Q of seed 001 eq. (13): [q_e, q_ė] for the two blocks, or its 2n diagonal entries."""
    extra = {"samples": 200} if kind == "classical_robust" else {}
    weights = [10.0, 4.0, 1.0, 2.0]
    _, ctrl = controller(spec_for({"kind": kind, "q_weights": weights, **extra}, nominal="center", uncertainty=SMALL))
    P = lyapunov(error_matrix(np.full(2, 225.0), np.full(2, 19.5)), np.diag(weights))
    q, dq, qd, dqd, ddqd, _ = arrays(STATES[0])
    z = P[2:, :2] @ (qd - q) + P[2:, 2:] @ (dqd - dq)
    step(ctrl, 0.0, q, dq, qd, dqd, ddqd)
    if kind == "classical_robust":
        close(ctrl.signals["z_norm"], np.linalg.norm(z))
    else:
        c = ctrl.constants()
        eig = np.linalg.eigvalsh(P)
        close([c["P_eig_min"], c["P_eig_max"]], [eig[0], eig[-1]])
        assert c["inflate"] == 1.0
    for bad, message in (
        ([1.0, 2.0, 3.0], r"expected 2 values \(e block, ė block\) or 4, got 3"),
        ([1.0, 0.0], r"Q must be positive definite: weights > 0"),
        ([1.0, 1.0, -1.0, 1.0], r"Q must be positive definite: weights > 0"),
    ):
        refused({"kind": kind, "q_weights": bad, **extra}, message, "controller.q_weights")


def test_ia_id_constants_follow_the_gains_and_the_inflation():
    _, ctrl = controller(
        spec_for(
            {"kind": "ia_id", "kp": [100.0, 50.0], "kd": [30.0, 12.0], "inflate": 1.5},
            nominal="center",
            uncertainty=SMALL,
        )
    )
    P = lyapunov(error_matrix(np.array([100.0, 50.0]), np.array([30.0, 12.0])), np.diag([10.0, 10.0, 1.0, 1.0]))
    c = ctrl.constants()
    assert c == pytest.approx(
        {"P_eig_min": np.linalg.eigvalsh(P)[0], "P_eig_max": np.linalg.eigvalsh(P)[-1], "inflate": 1.5}
    )
    assert set(c) == set(ctrl.tags.logging.constant_units)


# -- IA-PB (seed 001 §III-B) ------------------------------------------------------------------------


def test_ia_pb_with_interval_rnea_is_eq_19_around_its_own_enclosure():
    """seed 001 eq. (19), (29) with the IANEA enclosure: nominal torque by RNEA polarisation (here: M, C, g)."""
    from tests.law_reference import Model, vertex_hull

    exp, ctrl = controller(spec_for({"kind": "ia_pb", "variant": "guub", "bounds": "interval_rnea", "k_r": 15.0}))
    q, dq, qd, dqd, ddqd, _ = arrays(STATES[0])
    e, de = qd - q, dqd - dq
    dq_a, ddq_a, r = dqd + 15.0 * e, ddqd + 15.0 * de, de + 15.0 * e
    command = step(ctrl, 0.0, q, dq, qd, dqd, ddqd)
    lower, upper = ctrl.signals["perturbation_lower"], ctrl.signals["perturbation_upper"]
    exact_lo, exact_hi = vertex_hull(exp, lambda m: m.passivity(q, dq, dq_a, ddq_a))
    assert np.all(lower <= exact_lo + 1e-9) and np.all(upper >= exact_hi - 1e-9)
    rho = np.linalg.norm(np.maximum(np.abs(lower), np.abs(upper)))
    nominal = Model(exp.robot, exp.nominal.theta)
    close(command, nominal.passivity(q, dq, dq_a, ddq_a) + (rho + 1.0) * r)


def test_ia_pb_integral_stops_at_integral_stop():
    """seed 001 §IV-D practice: κ(t), φ(t) integrate only on [integral_start, integral_stop)."""
    _, ctrl = controller(spec_for({"kind": "ia_pb", "integral_stop": 0.002, "epsilon": 0.01}, uncertainty=SMALL))
    for t in (0.0, 0.001, 0.002, 0.003, 0.004):
        step(ctrl, t, *STATES[0][:5])
    e_norm = np.linalg.norm(np.subtract(STATES[0][2], STATES[0][0]))
    integral = 2 * e_norm * 1e-3  # the samples at t = 0 and 0.001 only
    close(ctrl.signals["kappa"], 1.0 + 2.0 * integral)
    close(ctrl.signals["phi"], 1.0 + 500.0 * integral)


def test_ia_pb_f_constant_defaults_to_epsilon():
    """Footnote 4: f = α outside the ε-ball; without f_constant, α = ε."""
    _, ctrl = controller(spec_for({"kind": "ia_pb", "f": "constant", "epsilon": 0.05}, uncertainty=SMALL))
    step(ctrl, 0.0, *STATES[0][:5])
    step(ctrl, 0.001, *STATES[0][:5])
    close(ctrl.signals["kappa"], 1.0 + 2.0 * 0.05 * 1e-3)


def test_ia_pb_ultimate_bound_is_sqrt_lambda_ratio_over_kappa_p():
    """§III-B-1: ‖r‖ ≤ (1/κP) sqrt(λM/λm), λ over the set (payload: one generator, extremes at its ends)."""
    _, ctrl = controller(spec_for({"kind": "ia_pb", "kappa_p": 2.0}, nominal="center", uncertainty=SMALL))
    c = ctrl.constants()
    assert 0 < c["lambda_m"] < c["lambda_M"] and c["inflate"] == 1.0
    close(ctrl.tags.theory.ultimate_bound, np.sqrt(c["lambda_M"] / c["lambda_m"]) / 2.0)
    assert set(c) == set(ctrl.tags.logging.constant_units)


@pytest.mark.parametrize(
    "ctrl, message, path",
    [
        ({"kind": "ia_pb", "k_r": [15.0, 0.0]}, r"Kr must be positive definite: every k_r > 0", "controller.k_r"),
        ({"kind": "ia_pb", "k_r": -1.0}, r"Kr must be positive definite: every k_r > 0", "controller.k_r"),
        (
            {"kind": "ia_pb", "variant": "guub", "kappa_i": 3.0},
            r"kappa_i is only used by variant: robust_performance",
            "controller.kappa_i",
        ),
        (
            {"kind": "ia_pb", "variant": "guub", "integral_stop": 3.0},
            r"integral_stop is only used by variant: robust_performance",
            "controller.integral_stop",
        ),
        (
            {"kind": "ia_pb", "integral_start": 2.0, "integral_stop": 2.0},
            r"integral_stop must come after integral_start",
            "controller.integral_stop",
        ),
    ],
)
def test_ia_pb_refuses_inconsistent_parameters(ctrl, message, path):
    refused(ctrl, message, path)


def test_ia_pb_guub_accepts_its_own_parameters():
    _, ctrl = controller(
        spec_for({"kind": "ia_pb", "variant": "guub", "kappa_p": 2.0, "phi_p": 3.0, "k_r": 5.0}, uncertainty=SMALL)
    )
    step(ctrl, 0.0, *STATES[0][:5])
    step(ctrl, 0.001, *STATES[0][:5])
    assert ctrl.signals["kappa"] == 2.0 and ctrl.signals["phi"] == 3.0  # no integral in the GUUB variant


# -- refusals of the other controllers: one message naming the key ------------------------------------

REFUSED = [
    ({"kind": "classical_robust", "delta": 0.0, "samples": 50}, r"the boundary layer must be positive", "delta"),
    (
        {"kind": "classical_robust", "nominal_inertia": "model", "samples": 200},
        (
            r"the sampled set gives α_cr = max‖I − M⁻¹M0‖ = 4\.9\d* ≥ 1; the design needs α_cr < 1 "
            r"\(try nominal_inertia: scalar, footnote 5, or a smaller set\)"
        ),
        "nominal_inertia",
    ),
    ({"kind": "r_alpha", "alpha": 0.0, "samples": 50}, r"the convergence rate must be positive", "alpha"),
    ({"kind": "r_alpha", "r": -0.1, "samples": 50}, r"the tolerance must be positive", "r"),
    (
        {"kind": "r_alpha", "alpha": 2.0, "Lambda": [2.0, 1.9], "samples": 50},
        r"must be ≥ α = 2 on every joint \(seed 001 §IV-A-2\)",
        "Lambda",
    ),
    (
        {"kind": "r_alpha", "Q": 1e-3, "samples": 50},
        r"must be ≥ α β1 = [0-9.]+ on every joint \(seed 001 §IV-A-2\)",
        "Q",
    ),
    (
        {"kind": "r_alpha", "delta": 1e9, "samples": 50},
        r"must satisfy 0 < δ ≤ \(α r\)² λ_min\(Q\) β0/β1 = 0\.0\d+",
        "delta",
    ),
    (
        {"kind": "r_alpha", "delta": -1.0, "samples": 50},
        r"must satisfy 0 < δ ≤ \(α r\)² λ_min\(Q\) β0/β1 = [0-9.]+",
        "delta",
    ),
    (
        {"kind": "adaptive_sliding_mode", "alpha": [0.1, 0.2]},
        r"expected one value or 3 \(for K̂0, K̂1, K̂2\), got 2",
        "alpha",
    ),
    ({"kind": "adaptive_sliding_mode", "k_hat0": [0.1, 0.0, 0.1]}, r"must be positive", "k_hat0"),
    ({"kind": "adaptive_sliding_mode", "alpha": -0.1}, r"must be positive", "alpha"),
    (
        {"kind": "you_hall", "c": [1.0, 1.0, 1.0]},
        (
            r"known bound coefficients are only used with adaptive: false "
            r"\(the adaptive law starts from c_hat0\)"
        ),
        "c",
    ),
    ({"kind": "you_hall", "adaptive": False, "c": [1.0], "P_s": [1.0]}, r"P_s is only used with adaptive: true", "P_s"),
    (
        {"kind": "you_hall", "adaptive": False, "c": [1.0], "omega_s": 0.2},
        r"omega_s is only used with adaptive: true",
        "omega_s",
    ),
    (
        {"kind": "you_hall", "adaptive": False, "c": [1.0], "c_hat0": [0.0]},
        r"c_hat0 is only used with adaptive: true",
        "c_hat0",
    ),
    ({"kind": "you_hall", "adaptive": False}, r"the non-adaptive controller needs the bound coefficients `c`", "c"),
    ({"kind": "you_hall", "adaptive": False, "c": [1.0, -0.1]}, r"bound coefficients must be non-negative", "c"),
    ({"kind": "you_hall", "P_s": [1.0, 0.0]}, r"adaptation gains must be positive", "P_s"),
    (
        {"kind": "you_hall", "P_s": [1.0, 2.0], "c_hat0": [0.0]},
        r"ĉ\(0\) needs 2 values \(one per entry of P_s\)",
        "c_hat0",
    ),
    (
        {"kind": "hyperstable", "Q": [1.0, 2.0, 3.0], "bound_samples": 5},
        r"Q needs one positive value or 4 \(2n\) positive values",
        "Q",
    ),
    (
        {"kind": "hyperstable", "Q": 0.0, "bound_samples": 5},
        r"Q needs one positive value or 4 \(2n\) positive values",
        "Q",
    ),
    (
        {"kind": "rled_passivity_observer"},
        (
            r"RledPassivityObserver commands armature voltages; robot planar2 "
            r"declares no motors \(sidecar `motors:`\)"
        ),
        None,
    ),
    (
        {"kind": "rled_adaptive_backstepping"},
        (
            r"RledAdaptiveBackstepping commands armature voltages; robot "
            r"planar2 declares no motors \(sidecar `motors:`\)"
        ),
        None,
    ),
]


@pytest.mark.parametrize("ctrl, message, key", REFUSED, ids=[f"{c['kind']}-{k}" for c, _, k in REFUSED])
def test_controllers_refuse_bad_parameters_naming_the_key(ctrl, message, key):
    uncertainty = UNCERTAINTY_WIDE if ctrl.get("nominal_inertia") == "model" else SMALL
    refused(ctrl, message, "controller" if key is None else f"controller.{key}", uncertainty_override=uncertainty)


# -- constants and corner cases of the other laws ---------------------------------------------------


def test_classical_robust_constants_are_the_rho_cr_of_section_iv_a_1():
    _, ctrl = controller(
        spec_for(
            {"kind": "classical_robust", "kp": [225.0, 100.0], "kd": [19.5, 30.0], "samples": 300},
            nominal="center",
            uncertainty=SMALL,
        )
    )
    c = ctrl.constants()
    gain_norm = np.linalg.norm(np.hstack([np.diag([225.0, 100.0]), np.diag([19.5, 30.0])]), 2)
    a = c["alpha_cr"]
    close(c["rho_cr_0"], (a * c["Q_M"] + c["B_M"] * (c["eta_cr"] + c["beta_d"])) / (1 - a))
    close(c["rho_cr_per_xi"], a * gain_norm / (1 - a))
    assert c["bound_method"] == "sampling" and c["samples"] == 300
    assert set(c) <= set(ctrl.tags.logging.constant_units) and 0 < c["B_m"] <= c["B_M"]


def test_r_alpha_constants_report_the_design():
    _, ctrl = controller(
        spec_for(
            {"kind": "r_alpha", "alpha": 1.5, "r": 0.2, "Lambda": [2.0, 3.0], "samples": 300},
            nominal="center",
            uncertainty=SMALL,
        )
    )
    c = ctrl.constants()
    assert c["Lambda"] == [2.0, 3.0] and c["alpha"] == 1.5 and c["r"] == 0.2
    close(c["Q"], [1.5 * c["beta1"]] * 2)
    assert c["bound_method"] == "sampling" and c["samples"] == 300 and c["delta"] == c["delta_max"]
    assert 0 < c["beta0"] <= c["beta1"] and set(c) <= set(ctrl.tags.logging.constant_units)


def test_adaptive_sliding_mode_constants_and_one_value_for_three_gains():
    _, ctrl = controller(
        spec_for(
            {"kind": "adaptive_sliding_mode", "Lambda": [25.0, 40.0], "k_hat0": 0.2, "alpha": 0.5}, uncertainty=SMALL
        )
    )
    assert ctrl.constants() == {
        "Lambda": [25.0, 40.0],
        "Q": [25.0, 25.0],
        "alpha_adapt": [0.5, 0.5, 0.5],
        "k_hat0": [0.2, 0.2, 0.2],
        "adaptation_law": "leakage",
    }
    assert set(ctrl.constants()) == set(ctrl.tags.logging.constant_units)


def test_spong_rho_with_many_generators_is_the_sound_triangle_bound():
    """seed 002 §5: ρ ≥ ‖θ − θ0‖; beyond 16 generators ‖c − θ0‖ + min(Σ‖g_i‖, ‖G‖₂ √k)."""
    exp, ctrl = controller(
        spec_for(
            {"kind": "spong_robust", "rho_scale": 2.0},
            nominal="lower",
            uncertainty={
                "scale": 0.1,
                **UNCERTAINTY_WIDE,
                "friction": {"viscous": [0.1, 0.3], "coulomb": [0.0, 0.1], "armature": [0.0, 0.01]},
            },
        )
    )
    Z = exp.uncertainty.parameters
    assert Z.k > 16
    G = Z.generators
    rho = np.linalg.norm(Z.center - exp.nominal.theta) + min(
        np.linalg.norm(G, axis=0).sum(), np.linalg.norm(G, 2) * np.sqrt(Z.k)
    )
    c = ctrl.constants()
    assert c["rho_method"] == "triangle" and c["epsilon"] == 0.07
    close(c["rho"], 2.0 * rho)


def test_spong_rho_without_generators_is_the_offset_of_the_nominal_model():
    exp, ctrl = controller(
        spec_for(
            {"kind": "spong_robust"}, nominal={"theta": {"link2.m": 5.5}}, uncertainty={"disturbance": {"bound": 0.1}}
        )
    )
    assert exp.uncertainty.parameters.k == 0
    c = ctrl.constants()
    assert c["rho_method"] == "vertices"
    close(c["rho"], np.linalg.norm(exp.uncertainty.parameters.center - exp.nominal.theta))
    assert c["rho"] > 0


def test_you_hall_postcompensation_is_zero_when_phi_and_eta_vanish():
    """seed 000 (6) with Φ̂ = ĉ(0) U = 0 and σ = 0: 0/0 is taken as 0, T = T̄_m."""
    from tests.law_reference import Model

    exp, ctrl = controller(spec_for({"kind": "you_hall", "sigma": 0.0}, uncertainty=SMALL))
    nominal = Model(exp.robot, exp.nominal.theta)
    q, dq, qd, dqd, ddqd, _ = arrays(STATES[0])
    e_p, de_p = q - qd, dq - dqd
    de_r, dde_r = dqd - 2.0 * e_p, ddqd - 2.0 * de_p
    expected = nominal.M(qd) @ dde_r + nominal.C(qd, dqd) @ de_r + nominal.g(qd) + nominal.f(dqd) - 200.0 * (dq - de_r)
    close(step(ctrl, 0.0, q, dq, qd, dqd, ddqd), expected)
    assert ctrl.signals["phi_hat"] == 0.0


def test_slotine_li_gamma_per_parameter():
    """θ̂̇ = −Γ Yᵀ s with a diagonal Γ given per parameter (zero: that parameter is not adapted)."""
    from tests.law_reference import passivity_regressor

    exp, ctrl = controller(spec_for({"kind": "slotine_li", "gamma": [0.0] * 25 + [3.0]}, uncertainty=SMALL))
    q, dq, qd, dqd, ddqd, _ = arrays(STATES[0])
    step(ctrl, 0.0, q, dq, qd, dqd, ddqd)
    v, a = dqd - 5.0 * (q - qd), ddqd - 5.0 * (dq - dqd)
    Y = passivity_regressor(exp.robot, exp.nominal.theta, q, dq, v, a)
    step(ctrl, 0.001, q, dq, qd, dqd, ddqd)
    expected = exp.nominal.theta.copy()
    expected[25] -= 1e-3 * 3.0 * (Y.T @ (dq - v))[25]
    close(ctrl.signals["theta_hat"], expected)


def test_hyperstable_constants_have_units_and_a_sound_c3():
    _, ctrl = controller(spec_for({"kind": "hyperstable", "bound_samples": 10}, nominal="center", uncertainty=SMALL))
    c = ctrl.constants()
    assert set(c) == set(ctrl.tags.logging.constant_units)
    assert 0 <= c["c3_sampled"] <= c["c3"] < 1 and c["bound_samples"] >= 10 and c["bound_subboxes"] >= 1


def test_ia_pb_accepts_any_positive_k_r_and_integrates_on_the_epsilon_sphere():
    """Kr > 0 (not ≥ 1) is all eq. (20) needs; f(‖e‖) acts from ‖e‖ = ε on (‖e‖ ≥ ε, eq. (30))."""
    exp, ctrl = controller(spec_for({"kind": "ia_pb", "k_r": [0.5, 0.25], "epsilon": 0.5}, uncertainty=SMALL))
    state = ([0.0, 0.3], [0.0, 0.0], [0.5, 0.3], [0.0, 0.0], [0.0, 0.0])  # ‖e‖ = 0.5 = ε exactly
    step(ctrl, 0.0, *state)
    step(ctrl, exp.dt, *state)
    close(ctrl.signals["kappa"], 1.0 + 2.0 * 0.5 * exp.dt)


def test_ia_pb_ultimate_bound_is_nan_when_the_set_holds_a_non_positive_inertia():
    """λm ≤ 0 somewhere in the told set: (1/κP) sqrt(λM/λm) has no meaning, the bound is NaN."""
    wide = {"links": {"link2": {"mass": [-8.0, 12.0]}}}
    _, ctrl = controller(spec_for({"kind": "ia_pb"}, nominal="center", uncertainty=wide))
    assert ctrl.constants()["lambda_m"] <= 0
    assert math.isnan(ctrl.tags.theory.ultimate_bound)


def test_r_alpha_refuses_a_zero_tolerance_or_boundary_layer_and_a_singular_set():
    refused({"kind": "r_alpha", "r": 0.0, "samples": 50}, r"the tolerance must be positive", "controller.r")
    refused(
        {"kind": "r_alpha", "delta": 0.0, "samples": 50},
        r"must satisfy 0 < δ ≤ \(α r\)² λ_min\(Q\) β0/β1 = [0-9.]+",
        "controller.delta",
    )
    refused(
        {"kind": "r_alpha", "samples": 200},
        r"the sampled λ_min\(M\) is not positive: the set admits a singular inertia",
        "controller.samples",
        uncertainty_override={"links": {"link2": {"mass": [-8.0, 12.0]}}},
    )


def test_r_alpha_takes_an_explicit_state_box():
    box = {"q": [[-1.0, 1.0], [0.0, 2.0]], "dq": [[-1.0, 1.0], [-2.0, 2.0]]}
    _, ctrl = controller(
        spec_for({"kind": "r_alpha", "samples": 100, "state_box": box}, nominal="center", uncertainty=SMALL)
    )
    b = ctrl.state_box()
    np.testing.assert_array_equal(np.column_stack([b.q_lo, b.q_hi]), box["q"])
    np.testing.assert_array_equal(np.column_stack([b.dq_lo, b.dq_hi]), box["dq"])


def test_classical_robust_refuses_alpha_cr_just_above_one_and_takes_an_explicit_state_box():
    """1/(1 − α_cr) needs α_cr < 1 strictly: a 0–1.5 kg payload with M0 = M(q, θ0) gives α_cr ≈ 1.5."""
    refused(
        {"kind": "classical_robust", "nominal_inertia": "model", "samples": 200},
        r"the sampled set gives α_cr = max‖I − M⁻¹M0‖ = 1\.4\d* ≥ 1; .*",
        "controller.nominal_inertia",
        uncertainty_override={"payload": {"link": "tool", "mass": [0.0, 1.5]}},
    )
    box = {"q": [[-1.0, 1.0], [0.0, 2.0]], "dq": [[-1.0, 1.0], [-2.0, 2.0]], "ddq_norm": 3.0}
    _, ctrl = controller(
        spec_for({"kind": "classical_robust", "samples": 100, "state_box": box}, nominal="center", uncertainty=SMALL)
    )
    b = ctrl.state_box()
    np.testing.assert_array_equal(np.column_stack([b.q_lo, b.q_hi]), box["q"])
    assert ctrl.constants()["Q_M"] == 3.0


def test_spong_rho_is_the_vertex_maximum_up_to_sixteen_generators():
    """seed 002 §5: for k ≤ 16 generators ρ is the exact maximum of ‖θ − θ0‖ over the 2^k vertices."""
    from tests.law_reference import vertices

    sixteen = {"scale": 0.1, "friction": {"viscous": [0.1, 0.3], "coulomb": [0.0, 0.1], "armature": [0.0, 0.01]}}
    exp, ctrl = controller(spec_for({"kind": "spong_robust"}, nominal="lower", uncertainty=sixteen))
    assert exp.uncertainty.parameters.k == 16
    c = ctrl.constants()
    assert c["rho_method"] == "vertices"
    close(c["rho"], np.linalg.norm(vertices(exp) - exp.nominal.theta, axis=1).max())


def test_you_hall_known_bounds_may_have_zero_coefficients():
    _, ctrl = controller(spec_for({"kind": "you_hall", "adaptive": False, "c": [0.0, 2.0, 0.0]}, uncertainty=SMALL))
    step(ctrl, 0.0, *STATES[0][:5])
    e = np.concatenate([np.subtract(STATES[0][0], STATES[0][2]), np.subtract(STATES[0][1], STATES[0][3])])
    close(ctrl.signals["phi_hat"], 2.0 * np.linalg.norm(e))


# -- the current loop around a torque controller (seed 004 eq. (2)-(3)) ---------------------------------


def test_the_current_loop_presents_the_inner_controller_as_its_own():
    from robctl.controllers import REGISTRY
    from tests.helpers import RLED_STATES, rled_spec

    inner = {"kind": "ia_pb", "variant": "guub", "current_loop": {"kp": 5.0, "ki": 30.0}}
    exp, ctrl = controller(rled_spec(inner))
    assert ctrl.tags.capability.command_kind == "voltage" and isinstance(ctrl, BoundingController)
    assert ctrl.tags.description == REGISTRY["ia_pb"].tags.description
    assert ctrl.tags.capability.measures == ("q", "dq", "tau", "current")
    assert ctrl.tags.logging.constant_units["current_loop_kp"] == "V/A"
    assert ctrl.tags.logging.constant_units["current_loop_ki"] == "V/(A*s)"
    assert set(REGISTRY["ia_pb"].tags.logging.constant_units) <= set(ctrl.tags.logging.constant_units)
    assert ctrl.signal_units["current_des"] == "A" and ctrl.signal_units["r_norm"] == "rad/s"
    c = ctrl.constants()
    assert c["current_loop_kp"] == 5.0 and c["current_loop_ki"] == 30.0 and "lambda_m" in c
    assert ctrl.tags.theory.ultimate_signal == "r_norm" and ctrl.tags.theory.ultimate_bound > 0
    q, _, qd, dqd, ddqd, _, current = RLED_STATES[0]
    step(ctrl, 0.0, q, [0.2], qd, dqd, ddqd, current=current)
    point = ctrl.perturbation_point()
    assert point is not None and np.all(point[0] == q)
    mot = exp.nominal_motors
    close(ctrl.torque_command, ctrl.signals["current_des"] * mot.gear * mot.K_T)  # I* = τ/(N K_T0), unclipped
    assert ctrl.state_box() is None


def test_the_current_loop_limits_the_desired_current_and_freezes_its_integral_at_the_voltage_limit():
    """I* = sat(τ/(N K_T0), ±τ_max/(N K_T0)); the integral only runs while |v| < v_max (conditional integration)."""
    from tests.helpers import rled_spec

    gains = {"kind": "pd", "kp": 500.0, "kd": 0.0, "current_loop": {"kp": 200.0, "ki": 100.0}}
    exp, ctrl = controller({**rled_spec(gains), "actuators": {"torque_limit": 0.5}})
    mot = exp.nominal_motors
    kt0, kb0, i_max = mot.gear * mot.K_T, mot.gear * mot.K_B, 0.5 / (mot.gear * mot.K_T)
    integral, clipped, frozen = np.zeros(1), False, False
    for t, (q, current) in zip([0.0, 1e-3, 2e-3], [([1.2], [0.0]), ([0.8], [0.5]), ([1.0], [0.55])]):
        step(ctrl, t, q, [0.1], [1.0], [0.0], [0.0], current=current)
        tau = 500.0 * (1.0 - q[0]) - 0.0
        i_des = np.clip(tau / kt0, -i_max, i_max)
        close(ctrl.signals["current_des"], i_des)
        v = mot.R * i_des + kb0 * 0.1 + 200.0 * (i_des - current) + 100.0 * integral
        close(ctrl.command, v)
        free = np.abs(v) < mot.voltage_limit
        integral = integral + np.where(free, exp.dt * (i_des - current), 0.0)
        clipped |= bool(np.any(np.abs(i_des) == i_max))
        frozen |= not bool(np.all(free))
    assert clipped and frozen and np.all(integral != 0)  # every branch taken


@pytest.mark.parametrize(
    "spec_ctrl, robot, message, path",
    [
        (
            {"kind": "pd"},
            "rled1",
            (
                r"robot rled1 is driven by DC motors and pd commands torques: give "
                r"`current_loop: \{kp: \.\.\., ki: \.\.\.\}` \(V/A, V/\(A·s\)\)"
            ),
            "controller",
        ),
        (
            {"kind": "pd", "current_loop": {"kp": 5.0}},
            "planar2",
            r"robot planar2 is torque-driven \(no sidecar `motors:`\): remove current_loop",
            "controller.current_loop",
        ),
        (
            {"kind": "rled_passivity_observer", "current_loop": {"kp": 5.0}},
            "rled1",
            r"current_loop is for torque controllers; this one commands voltages",
            "controller.current_loop",
        ),
    ],
)
def test_actuators_refuse_a_command_the_robot_cannot_take(spec_ctrl, robot, message, path):
    from tests.helpers import rled_spec

    spec = rled_spec(spec_ctrl) if robot == "rled1" else spec_for(spec_ctrl, uncertainty=SMALL)
    with pytest.raises(SpecError) as err:
        controller(spec)
    assert re.fullmatch(message, err.value.message), err.value.message
    assert err.value.path == path


def test_slotine_li_projection_starts_from_the_nominal_model_clipped_into_the_set():
    """With projection, θ̂(0) is θ0 clipped to the set's interval hull (here θ0 = 0.8 θ_plant lies outside)."""
    exp, ctrl = controller(spec_for({"kind": "slotine_li", "projection": True}, nominal=0.8, uncertainty=SMALL))
    Z = exp.uncertainty.parameters
    lo, hi = Z.center - np.abs(Z.generators).sum(axis=1), Z.center + np.abs(Z.generators).sum(axis=1)
    assert np.any(exp.nominal.theta < lo) or np.any(exp.nominal.theta > hi)
    step(ctrl, 0.0, *STATES[0][:5])
    close(ctrl.signals["theta_hat"], np.clip(exp.nominal.theta, lo, hi))


def test_slotine_li_refuses_a_gamma_of_the_wrong_length_naming_the_parameters():
    with pytest.raises(SpecError) as err:
        controller(spec_for({"kind": "slotine_li", "gamma": [1.0, 2.0]}, uncertainty=SMALL))
    assert err.value.path == "controller.gamma"
    expected = "gamma needs one non-negative value or 26 (one per parameter: link1.m, link1.mx, link1.my, …)"
    assert err.value.message == expected


def test_the_current_loop_passes_time_params_and_signals_through_and_integrates():
    """The wrapper steps the inner controller at the same t, keeps its params, bound method, state-box
    flag and signals, and accumulates ∫(I* − I) over free samples."""
    from tests.helpers import rled_spec
    from tests.law_reference import Measurement, ReferenceSample

    inner = {"kind": "ia_pb", "epsilon": 1e-3, "integral_start": 0.001, "current_loop": {"kp": 1.0, "ki": 50.0}}
    exp, ctrl = controller(rled_spec(inner))
    assert (
        ctrl.params.kind == "ia_pb"
        and ctrl.tags.theory.bound_method == "exact"
        and not ctrl.tags.theory.state_box_covers_ddq
    )
    mot = exp.nominal_motors
    kt0, kb0 = mot.gear * mot.K_T, mot.gear * mot.K_B
    integral, kappas = np.zeros(1), []
    for t in (0.0, 0.001, 0.002, 0.003):
        meas = Measurement(np.array([1.1]), np.array([0.1]), np.full(1, np.nan), np.array([0.2]))
        out = ctrl.step(t, meas, ReferenceSample(np.array([1.0]), np.zeros(1), np.zeros(1), np.zeros(1)))
        assert out.signals is ctrl.signals and "current_des" in out.signals and "kappa" in out.signals
        i_des = ctrl.torque_command / kt0
        close(out.command, mot.R * i_des + kb0 * 0.1 + 1.0 * (i_des - 0.2) + 50.0 * integral)
        assert np.all(np.abs(out.command) < mot.voltage_limit)
        integral = integral + exp.dt * (i_des - 0.2)
        kappas.append(float(ctrl.signals["kappa"]))
    assert kappas[0] == kappas[1] == 1.0 < kappas[2] < kappas[3]  # the inner integral starts at t = 0.001 s
    _, classical = controller(rled_spec({"kind": "classical_robust", "samples": 100, "current_loop": {"kp": 1.0}}))
    assert classical.tags.theory.state_box_covers_ddq and classical.state_box() is not None
