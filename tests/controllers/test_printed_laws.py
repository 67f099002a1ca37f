"""Every controller's printed law, recomputed independently at fixed states (to 1e-10).

Each test builds its controller through the public path (spec dict →
`robctl.spec.spec_from_data` → `robctl.experiment.build_experiment` →
`make_controller`, `reset`, `step`) and recomputes the command from the
paper's equation with `law_reference` (Pinocchio's crba, Coriolis matrix,
gravity, RNEA and joint-torque regressor on the nominal parameters; bounds
from the vertices of the told set). Offline constants that are sampled
(classical robust, r-α) or built by a long sound procedure (hyperstable
c1…c4) are read from the controller's `constants()`; the law around them is
recomputed here. Each test cites its seed file and equation.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.helpers import RLED_STATES, STATES, arrays, close, rled_spec, spec_for
from tests.law_reference import (
    Model,
    controller,
    error_matrix,
    joint_torque_regressor,
    lyapunov,
    passivity_regressor,
    ramp_observer_step,
    step,
    vertex_hull,
    vertices,
)

DT = 1e-3


# -- seed 001 (Giusti, Liu, Althoff) ----------------------------------------------------------


@pytest.mark.parametrize("state", STATES)
def test_ia_id_is_eq_4_with_the_robust_term_of_eq_17(state):
    """seed 001_061f90cfaac33ab3.txt eq. (4), (7), (8), (11)-(13), (17):
    u = M0 y + n0 − v_ID, v_ID = −κP ‖ρ‖² Bᵀ P ξ, ρ the worst case of the exact hull of w_ID."""
    gains = {"kind": "ia_id", "kp": [225.0, 150.0], "kd": [19.5, 25.0], "q_weights": [10.0, 1.0], "kappa_p": 3.0}
    exp, ctrl = controller(spec_for(gains))
    q, dq, qd, dqd, ddqd, _ = arrays(state)
    e, de = qd - q, dqd - dq
    kp, kd = np.array(gains["kp"]), np.array(gains["kd"])
    y = ddqd + kd * de + kp * e
    nominal = Model(exp.robot, exp.nominal.theta)
    lower, upper = vertex_hull(exp, lambda m: m.inverse_dynamics(q, dq, y))  # eq. (7), exact hull
    rho = np.maximum(np.abs(lower), np.abs(upper))  # eq. (8)
    P = lyapunov(error_matrix(kp, kd), np.diag([10.0, 10.0, 1.0, 1.0]))  # eq. (13)
    B = np.vstack([np.zeros((2, 2)), np.eye(2)])
    z = B.T @ P @ np.concatenate([e, de])  # Bᵀ P ξ, eq. (11)
    expected = nominal.M(q) @ y + nominal.C(q, dq) @ dq + nominal.g(q) + nominal.f(dq) + 3.0 * (rho @ rho) * z
    command = step(ctrl, 0.0, q, dq, qd, dqd, ddqd)
    close(command, expected)
    close(ctrl.signals["perturbation_lower"], lower)
    close(ctrl.signals["perturbation_upper"], upper)


def test_ia_id_with_interval_rnea_applies_eq_17_to_its_own_enclosure():
    """seed 001 eq. (4), (17) with the IANEA enclosure of §III-D: the law around the logged bound,
    which must contain the exact hull (eq. (8)), and the nominal torque by RNEA."""
    exp, ctrl = controller(spec_for({"kind": "ia_id", "bounds": "interval_rnea"}))
    q, dq, qd, dqd, ddqd, _ = arrays(STATES[0])
    e, de = qd - q, dqd - dq
    y = ddqd + 19.5 * de + 225.0 * e
    command = step(ctrl, 0.0, q, dq, qd, dqd, ddqd)
    lower, upper = ctrl.signals["perturbation_lower"], ctrl.signals["perturbation_upper"]
    exact_lo, exact_hi = vertex_hull(exp, lambda m: m.inverse_dynamics(q, dq, y))
    assert np.all(lower <= exact_lo + 1e-9) and np.all(upper >= exact_hi - 1e-9)
    rho = np.maximum(np.abs(lower), np.abs(upper))
    P = lyapunov(error_matrix(np.full(2, 225.0), np.full(2, 19.5)), np.diag([10.0, 10.0, 1.0, 1.0]))
    z = P[2:, :2] @ e + P[2:, 2:] @ de
    nominal = Model(exp.robot, exp.nominal.theta)
    close(command, nominal.inverse_dynamics(q, dq, y) + 3.0 * (rho @ rho) * z)


def _ia_pb_expected(exp, state, k_r, kappa, phi):
    q, dq, qd, dqd, ddqd, _ = arrays(state)
    e, de = qd - q, dqd - dq
    dq_a = dqd + k_r * e  # eq. (20)
    ddq_a = ddqd + k_r * de  # its derivative
    r = de + k_r * e  # eq. (22)
    lower, upper = vertex_hull(exp, lambda m: m.passivity(q, dq, dq_a, ddq_a))  # eq. (23), (24)
    rho = np.maximum(np.abs(lower), np.abs(upper))  # eq. (25)
    nominal = Model(exp.robot, exp.nominal.theta)
    u = nominal.passivity(q, dq, dq_a, ddq_a) + (kappa * np.linalg.norm(rho) + phi) * r  # eq. (19), (29)/(30)
    return u, lower, upper, np.linalg.norm(e)


@pytest.mark.parametrize("state", STATES)
def test_ia_pb_guub_is_eq_19_with_eq_29(state):
    """seed 001 eq. (19), (20), (22)-(25), (29): u = M0 q̈_a + C0 q̇_a + f0 + g0 + (κP ‖ρ‖ + φP) r."""
    gains = {"kind": "ia_pb", "variant": "guub", "k_r": [15.0, 9.0], "kappa_p": 1.5, "phi_p": 2.0}
    exp, ctrl = controller(spec_for(gains))
    expected, lower, upper, _ = _ia_pb_expected(exp, state, np.array([15.0, 9.0]), 1.5, 2.0)
    close(step(ctrl, 0.0, *state[:5]), expected)
    close(ctrl.signals["perturbation_lower"], lower)
    close(ctrl.signals["perturbation_upper"], upper)


def test_ia_pb_robust_performance_is_eq_30_with_growing_kappa_and_phi():
    """seed 001 eq. (30): κ(t) = κP + κI ∫f, φ(t) = φP + φI ∫f, f = ‖e‖ outside the ε-ball, 0 inside;
    the rectangle rule over [integral_start, integral_stop)."""
    gains = {
        "kind": "ia_pb",
        "k_r": 12.0,
        "kappa_p": 1.0,
        "phi_p": 1.0,
        "kappa_i": 2.0,
        "phi_i": 500.0,
        "epsilon": 0.015,
        "integral_start": 0.001,
    }
    exp, ctrl = controller(spec_for(gains))
    k_r = np.full(2, 12.0)
    integral = 0.0
    for t, state in zip([0.0, 0.001, 0.002, 0.003], [STATES[0], STATES[1], STATES[0], STATES[1]]):
        expected, *_, e_norm = _ia_pb_expected(exp, state, k_r, 1.0 + 2.0 * integral, 1.0 + 500.0 * integral)
        close(step(ctrl, t, *state[:5]), expected)
        if t >= 0.001 and e_norm >= 0.015:
            integral += e_norm * exp.dt
    assert integral > 0


def test_ia_pb_robust_performance_integral_is_zero_inside_the_epsilon_ball():
    """seed 001 eq. (30): f(‖e‖) = 0 for ‖e‖ < ε, and the constant α of footnote 4 outside with f: constant."""
    gains = {"kind": "ia_pb", "k_r": 15.0, "epsilon": 0.5, "f": "constant", "f_constant": 0.2}
    exp, ctrl = controller(spec_for(gains))
    k_r = np.full(2, 15.0)
    inside, outside = STATES[0], ([0.0, 0.0], *STATES[0][1:])  # ‖e‖ = 0.11 < ε, then ‖e‖ = 0.65 ≥ ε
    close(step(ctrl, 0.0, *inside[:5]), _ia_pb_expected(exp, inside, k_r, 1.0, 1.0)[0])
    close(step(ctrl, 0.001, *outside[:5]), _ia_pb_expected(exp, outside, k_r, 1.0, 1.0)[0])
    integral = 0.2 * exp.dt
    close(
        step(ctrl, 0.002, *inside[:5]),
        _ia_pb_expected(exp, inside, k_r, 1.0 + 2.0 * integral, 1.0 + 500.0 * integral)[0],
    )


@pytest.mark.parametrize("inertia", ["scalar", "model"])
def test_classical_robust_is_the_lyapunov_redesign_of_seed_001_section_iv_a_1(inertia):
    """seed 001 §IV-A-1: u = M0(q)(q̈_d + KD ė + KP e + ν_cr) + n0, ν_cr = ρ_cr z/max(‖z‖, δ), z = BᵀPξ,
    ρ_cr = (α Q_M + α ‖(KP, KD)‖ ‖ξ‖ + B_M (η + β_d)) / (1 − α); M0 = 2/(B_M + B_m) I (footnote 5)."""
    gains = {
        "kind": "classical_robust",
        "kp": [225.0, 100.0],
        "kd": [19.5, 30.0],
        "delta": 0.4,
        "samples": 400,
        "nominal_inertia": inertia,
    }
    small = {
        "payload": {"link": "tool", "mass": [0.0, 0.3]},
        "friction": {"viscous": [0.1, 0.12]},
        "disturbance": {"bound": 0.2},
    }
    exp, ctrl = controller(spec_for(gains, nominal="center", uncertainty=small))
    c = ctrl.constants()
    kp, kd = np.array(gains["kp"]), np.array(gains["kd"])
    alpha, B_M, B_m = c["alpha_cr"], c["B_M"], c["B_m"]
    gain_norm = np.linalg.norm(np.hstack([np.diag(kp), np.diag(kd)]), 2)
    P = lyapunov(error_matrix(kp, kd), np.diag([10.0, 10.0, 1.0, 1.0]))
    nominal = Model(exp.robot, exp.nominal.theta)
    for state in STATES:
        q, dq, qd, dqd, ddqd, _ = arrays(state)
        e, de = qd - q, dqd - dq
        xi = np.concatenate([e, de])
        z = P[2:] @ xi
        rho = (alpha * c["Q_M"] + alpha * gain_norm * np.linalg.norm(xi) + B_M * (c["eta_cr"] + c["beta_d"])) / (
            1 - alpha
        )
        nu = rho * z / max(np.linalg.norm(z), 0.4)
        y = ddqd + kd * de + kp * e + nu
        M0 = 2.0 / (B_M + B_m) * np.eye(2) if inertia == "scalar" else nominal.M(q)
        expected = M0 @ y + nominal.C(q, dq) @ dq + nominal.g(q) + nominal.f(dq)
        close(step(ctrl, 0.0, q, dq, qd, dqd, ddqd), expected)
        close(ctrl.signals["rho"], rho)
    if inertia == "scalar":
        close(c["M0_scalar"], 2.0 / (B_M + B_m))


def test_r_alpha_is_seed_002_eq_8():
    """seed 002_116e717fbd0db67c.txt (8), seed 001 §IV-A-2: u = Q r + ρ² r/(ρ‖r‖ + δ),
    ρ = β1‖q̈_a‖ + β2‖q̇_a‖‖q̇‖ + β3, δ = (α r)² λmin(Q) β0/β1 by default, Λ = α, Q = α β1."""
    _, ctrl = controller(spec_for({"kind": "r_alpha", "alpha": 2.0, "r": 0.2, "samples": 300}))
    c = ctrl.constants()
    b0, b1, b2, b3 = c["beta0"], c["beta1"], c["beta2"], c["beta3"]
    Lam, Q = 2.0, 2.0 * b1
    delta = (2.0 * 0.2) ** 2 * Q * b0 / b1
    close(c["delta"], delta)
    for state in STATES:
        q, dq, qd, dqd, ddqd, _ = arrays(state)
        e, de = qd - q, dqd - dq
        r = de + Lam * e
        dq_a, ddq_a = dqd + Lam * e, ddqd + Lam * de
        rho = b1 * np.linalg.norm(ddq_a) + b2 * np.linalg.norm(dq_a) * np.linalg.norm(dq) + b3
        expected = Q * r + rho**2 * r / (rho * np.linalg.norm(r) + delta)
        close(step(ctrl, 0.0, q, dq, qd, dqd, ddqd), expected)


def test_r_alpha_with_given_gains():
    """seed 002 (8) with Λ, Q, δ given (diagonal Q, λmin(Q) in the δ limit of (9))."""
    _, ctrl = controller(
        spec_for(
            {
                "kind": "r_alpha",
                "alpha": 1.0,
                "r": 0.3,
                "samples": 300,
                "Lambda": [3.0, 1.5],
                "Q": [400.0, 300.0],
                "delta": 0.01,
            }
        )
    )
    c = ctrl.constants()
    q, dq, qd, dqd, ddqd, _ = arrays(STATES[0])
    Lam, Q = np.array([3.0, 1.5]), np.array([400.0, 300.0])
    e, de = qd - q, dqd - dq
    r = de + Lam * e
    rho = (
        c["beta1"] * np.linalg.norm(ddqd + Lam * de)
        + c["beta2"] * np.linalg.norm(dqd + Lam * e) * np.linalg.norm(dq)
        + c["beta3"]
    )
    close(step(ctrl, 0.0, q, dq, qd, dqd, ddqd), Q * r + rho**2 * r / (rho * np.linalg.norm(r) + 0.01))
    close(c["delta_max"], 0.3**2 * 300.0 * c["beta0"] / c["beta1"])


@pytest.mark.parametrize("law", ["leakage", "printed"])
def test_adaptive_sliding_mode_is_eq_37_with_its_adaptation(law):
    """seed 001 eq. (37): u = Λ r + ρ sgn(r), r = ė + Q e, ρ = K̂0 + K̂1‖ξ‖ + K̂2‖ξ‖²;
    dK̂_i/dt = ‖r‖‖ξ‖^i − α_i K̂_i (leakage) or − α_i ‖ξ‖ (as printed), explicit Euler."""
    gains = {
        "kind": "adaptive_sliding_mode",
        "Lambda": [25.0, 20.0],
        "Q": [25.0, 30.0],
        "alpha": [0.07, 0.3, 0.5],
        "k_hat0": [0.1, 0.2, 0.3],
        "adaptation_law": law,
        "adaptive_start": 0.001,
    }
    exp, ctrl = controller(spec_for(gains))
    Lam, Qg, alpha = np.array([25.0, 20.0]), np.array([25.0, 30.0]), np.array([0.07, 0.3, 0.5])
    k_hat = np.array([0.1, 0.2, 0.3])
    for i, t in enumerate([0.0, 0.001, 0.002, 0.003]):
        q, dq, qd, dqd, ddqd, _ = arrays(STATES[i % 2])
        e, de = qd - q, dqd - dq
        r = de + Qg * e
        xi = np.linalg.norm(np.concatenate([e, de]))
        expected = Lam * r
        if t >= 0.001:
            expected = expected + (k_hat[0] + k_hat[1] * xi + k_hat[2] * xi**2) * np.sign(r)
        close(step(ctrl, t, q, dq, qd, dqd, ddqd), expected)
        close(ctrl.signals["k_hat"], k_hat)
        rho = k_hat[0] + k_hat[1] * xi + k_hat[2] * xi**2 if t >= 0.001 else 0.0
        close(ctrl.signals["rho"], rho)
        if t >= 0.001:
            leak = alpha * (k_hat if law == "leakage" else xi)
            k_hat = k_hat + exp.dt * (np.linalg.norm(r) * xi ** np.arange(3) - leak)


def test_adaptive_sliding_mode_without_the_adaptive_term_is_u_asm_1():
    """seed 001 §IV-C: adaptive: false gives u_asm,1 = Λ r only."""
    _, ctrl = controller(spec_for({"kind": "adaptive_sliding_mode", "adaptive": False}))
    q, dq, qd, dqd, ddqd, _ = arrays(STATES[0])
    close(step(ctrl, 0.5, q, dq, qd, dqd, ddqd), 25.0 * ((dqd - dq) + 25.0 * (qd - q)))
    assert ctrl.signals["rho"] == 0.0  # no switching gain without the adaptive term


# -- seed 002 (Zenieh & Corless): Spong (1992) --------------------------------------------------


@pytest.mark.parametrize("epsilon", [0.07, 1e6])
def test_spong_robust_is_seed_002_eq_11(epsilon):
    """seed 002 §5 eq. (11): u = Y(q, q̇, v, a)(θ0 + u_r) − Kσ, u_r = −ρ Yᵀσ/‖Yᵀσ‖ (‖Yᵀσ‖ > ε)
    or −(ρ/ε) Yᵀσ, v = q̇_d − Λq̃, a = q̈_d − Λ(q̇ − q̇_d), σ = q̇ − v, ρ = max over the set ‖θ − θ0‖."""
    exp, ctrl = controller(
        spec_for({"kind": "spong_robust", "Lambda": [1.0, 2.0], "K": [20.0, 15.0], "epsilon": epsilon})
    )
    theta0 = exp.nominal.theta
    rho = np.linalg.norm(vertices(exp) - theta0, axis=1).max()
    Lam, K = np.array([1.0, 2.0]), np.array([20.0, 15.0])
    for state in STATES:
        q, dq, qd, dqd, ddqd, _ = arrays(state)
        qt = q - qd
        v, a = dqd - Lam * qt, ddqd - Lam * (dq - dqd)
        sigma = dq - v
        Y = passivity_regressor(exp.robot, theta0, q, dq, v, a)
        w = Y.T @ sigma
        u_r = -rho * w / np.linalg.norm(w) if np.linalg.norm(w) > epsilon else -(rho / epsilon) * w
        close(step(ctrl, 0.0, q, dq, qd, dqd, ddqd), Y @ (theta0 + u_r) - K * sigma)
    close(ctrl.constants()["rho"], rho)
    assert ctrl.constants()["rho_method"] == "vertices"


# -- seed 000 (You & Hall) ----------------------------------------------------------------------


def test_you_hall_is_eq_2_plus_eq_6_with_adaptation_5():
    """seed 000_3b4f5ed51169e167.txt (2), (5), (6): T = M0(q_d) ë_r + C0(q_d, q̇_d) ė_r + G0(q_d) + f0(q̇_d)
    − K e_s − Φ̂² e_s/(‖e_s‖Φ̂ + η), η = σ e^(−κt), Φ̂ = U_s ĉ, ĉ̇ = P_s(U_sᵀ‖e_s‖ − ω_s ĉ)."""
    gains = {
        "kind": "you_hall",
        "K": [200.0, 150.0],
        "epsilon": [2.0, 3.0],
        "sigma": 0.1,
        "kappa": 0.5,
        "P_s": [15.0, 5.0, 5.0],
        "omega_s": 0.1,
        "c_hat0": [0.5, 0.2, 0.1],
    }
    exp, ctrl = controller(spec_for(gains))
    K, F, P_s = np.array([200.0, 150.0]), np.array([2.0, 3.0]), np.array([15.0, 5.0, 5.0])
    nominal = Model(exp.robot, exp.nominal.theta)
    c_hat = np.array([0.5, 0.2, 0.1])
    for i, t in enumerate([0.0, 0.001, 0.002]):
        q, dq, qd, dqd, ddqd, _ = arrays(STATES[i % 2])
        e_p, de_p = q - qd, dq - dqd
        de_r = dqd - F * e_p
        dde_r = ddqd - F * de_p
        e_s = dq - de_r
        T_m = nominal.M(qd) @ dde_r + nominal.C(qd, dqd) @ de_r + nominal.g(qd) + nominal.f(dqd) - K * e_s
        U = np.linalg.norm(np.concatenate([e_p, de_p])) ** np.arange(3)
        phi = U @ c_hat
        eta = 0.1 * np.exp(-0.5 * t)
        T_n = -(phi**2) * e_s / (np.linalg.norm(e_s) * phi + eta)
        close(step(ctrl, t, q, dq, qd, dqd, ddqd), T_m + T_n)
        close(ctrl.signals["c_hat"], c_hat)
        c_hat = c_hat + exp.dt * P_s * (U * np.linalg.norm(e_s) - 0.1 * c_hat)


def test_you_hall_with_known_bounds_keeps_c_fixed():
    """seed 000 (6) with the known bound Φ = U_s c of the authors' paper (I): no adaptation."""
    exp, ctrl = controller(spec_for({"kind": "you_hall", "adaptive": False, "c": [1.0, 2.0, 0.5]}))
    nominal = Model(exp.robot, exp.nominal.theta)
    for t, state in zip([0.0, 0.001], STATES):
        q, dq, qd, dqd, ddqd, _ = arrays(state)
        e_p, de_p = q - qd, dq - dqd
        de_r, dde_r = dqd - 2.0 * e_p, ddqd - 2.0 * de_p
        e_s = dq - de_r
        phi = np.linalg.norm(np.concatenate([e_p, de_p])) ** np.arange(3) @ [1.0, 2.0, 0.5]
        expected = (
            nominal.M(qd) @ dde_r
            + nominal.C(qd, dqd) @ de_r
            + nominal.g(qd)
            + nominal.f(dqd)
            - 200.0 * e_s
            - phi**2 * e_s / (np.linalg.norm(e_s) * phi + 0.1)
        )
        close(step(ctrl, t, q, dq, qd, dqd, ddqd), expected)


# -- seed 003 (Mahmoud & Kotob) -----------------------------------------------------------------


@pytest.mark.parametrize("boundary_layer", [0.0, 1e3])
@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_hyperstable_is_seed_003_eq_10_with_the_unit_vector_term_31(boundary_layer):
    """seed 003_9cfbf1fee71bece6.txt (9a), (10), (24)-(27), (31): T = D0(q)[a + u0] + C0 q̇ + g0 (+ f0),
    a = q̈_d − A1 e2 − A0 e1, v = BᵀPe, PA + AᵀP = −Q, u0 = −(v/‖v‖)(c1‖e‖ + c2‖e‖² + c4)/(1 − c3)
    (v/δ inside a boundary layer δ)."""
    gains = {
        "kind": "hyperstable",
        "kp": [100.0, 80.0],
        "kd": [20.0, 25.0],
        "Q": [1.0, 2.0, 3.0, 4.0],
        "bound_samples": 20,
        "boundary_layer": boundary_layer,
    }
    small = {
        "payload": {"link": "tool", "mass": [0.0, 0.5]},
        "friction": {"viscous": [0.1, 0.12]},
        "disturbance": {"bound": 0.1},
    }
    exp, ctrl = controller(spec_for(gains, nominal="center", uncertainty=small))
    c = ctrl.constants()
    A0, A1 = np.array([100.0, 80.0]), np.array([20.0, 25.0])
    P = lyapunov(error_matrix(A0, A1), np.diag([1.0, 2.0, 3.0, 4.0]))
    B = np.vstack([np.zeros((2, 2)), np.eye(2)])
    nominal = Model(exp.robot, exp.nominal.theta)
    for state in STATES:
        q, dq, qd, dqd, ddqd, _ = arrays(state)
        err = np.concatenate([q - qd, dq - dqd])
        v = B.T @ P @ err
        gain = (c["c1"] * np.linalg.norm(err) + c["c2"] * np.linalg.norm(err) ** 2 + c["c4"]) / (1 - c["c3"])
        u0 = -gain * v / max(np.linalg.norm(v), boundary_layer)
        a = ddqd - A1 * err[2:] - A0 * err[:2]
        expected = nominal.M(q) @ (a + u0) + nominal.C(q, dq) @ dq + nominal.g(q) + nominal.f(dq)
        close(step(ctrl, 0.0, q, dq, qd, dqd, ddqd), expected)
        close(ctrl.signals["u0"], u0)


# -- Slotine–Li (seed 004 property P3) ----------------------------------------------------------


@pytest.mark.parametrize("projection", [False, True])
def test_slotine_li_is_the_passivity_law_with_the_gradient_update(projection):
    """seed 004_7707b4f7c75821ae.txt property P3 as used by Slotine & Li (1987):
    τ = Y(q, q̇, q̇_r, q̈_r) θ̂ − K_D s, θ̂̇ = −Γ Yᵀ s, θ̂(0) = θ0 (clipped to the set's box with projection)."""
    gamma = 0.5
    exp, ctrl = controller(
        spec_for(
            {"kind": "slotine_li", "Lambda": [5.0, 4.0], "K": [20.0, 30.0], "gamma": gamma, "projection": projection}
        )
    )
    Lam, K = np.array([5.0, 4.0]), np.array([20.0, 30.0])
    Z = exp.uncertainty.parameters
    lo, hi = Z.center - np.abs(Z.generators).sum(axis=1), Z.center + np.abs(Z.generators).sum(axis=1)
    theta = exp.nominal.theta.copy()
    if projection:
        theta = np.clip(theta, lo, hi)
    for t, state in zip([0.0, 0.001, 0.002], [STATES[0], STATES[1], STATES[0]]):
        q, dq, qd, dqd, ddqd, _ = arrays(state)
        qt = q - qd
        v, a = dqd - Lam * qt, ddqd - Lam * (dq - dqd)
        s = dq - v
        Y = passivity_regressor(exp.robot, exp.nominal.theta, q, dq, v, a)
        close(step(ctrl, t, q, dq, qd, dqd, ddqd), Y @ theta - K * s)
        close(ctrl.signals["theta_hat"], theta)
        theta = theta - exp.dt * gamma * (Y.T @ s)
        if projection:
            theta = np.clip(theta, lo, hi)


# -- baselines ----------------------------------------------------------------------------------


@pytest.mark.parametrize("gravity, kp", [(False, [100.0, 60.0]), (True, [100.0, 60.0]), (False, [0.0, 60.0])])
def test_pd_is_kp_e_plus_kd_de_plus_optional_gravity(gravity, kp):
    """seed 001 §II-B sign convention, seed 000 §4 baseline: u = KP e + KD ė (+ g0(q)); a zero gain is allowed."""
    exp, ctrl = controller(spec_for({"kind": "pd", "kp": kp, "kd": [20.0, 7.0], "gravity_compensation": gravity}))
    nominal = Model(exp.robot, exp.nominal.theta)
    for state in STATES:
        q, dq, qd, dqd, ddqd, _ = arrays(state)
        expected = np.array(kp) * (qd - q) + np.array([20.0, 7.0]) * (dqd - dq)
        if gravity:
            expected = expected + nominal.g(q)
        close(step(ctrl, 0.0, q, dq, qd, dqd, ddqd), expected)
        close(ctrl.signals["e"], qd - q)


def test_computed_torque_is_seed_001_eq_4_without_the_robust_term():
    """seed 001 eq. (4) with v_ID = 0 (seed 003 eq. (10) with u0 = 0): u = M0(q) y + C0 q̇ + g0 + f0."""
    exp, ctrl = controller(spec_for({"kind": "computed_torque", "kp": [100.0, 400.0], "kd": [20.0, 40.0]}))
    nominal = Model(exp.robot, exp.nominal.theta)
    for state in STATES:
        q, dq, qd, dqd, ddqd, _ = arrays(state)
        y = ddqd + np.array([20.0, 40.0]) * (dqd - dq) + np.array([100.0, 400.0]) * (qd - q)
        expected = nominal.M(q) @ y + nominal.C(q, dq) @ dq + nominal.g(q) + nominal.f(dq)
        close(step(ctrl, 0.0, q, dq, qd, dqd, ddqd), expected)


# -- seed 004 (Trusca, Lazea, Dobra): motor-driven robots ---------------------------------------


def rled_step(ctrl, t, state):
    q, _, qd, dqd, ddqd, dddqd, current = state
    return step(ctrl, t, q, [np.nan], qd, dqd, ddqd, dddqd, current=current)


def test_rled_passivity_observer_is_the_eq_18_observer_with_the_passivity_law_and_eq_2():
    """seed 004 eq. (18), (2), (3), Fig. 1 comparison: τ* = M0 q̈_r + C0(q, q̂̇) q̇_r + g0 + f0(q̂̇) − K_D x̂̄2,
    I* = τ*/(N K_T0), v = R0 I + N K_B0 q̂̇ + L0 İ* − k2 (I − I*), İ* the backward difference."""
    gains = {"kind": "rled_passivity_observer", "p": 10.0, "k0": 200.0, "kd": 3.6, "k2": 10.0}
    exp, ctrl = controller(rled_spec(gains))
    mot = exp.nominal_motors
    kt0, kb0 = mot.gear * mot.K_T, mot.gear * mot.K_B
    nominal = Model(exp.robot, exp.nominal.theta)
    p, k0, dt = np.array([10.0]), np.array([200.0]), exp.dt
    eta = x1_prev = i_prev = None
    for t, state in zip([0.0, dt], RLED_STATES):
        q, _, qd, dqd, ddqd, _, current = arrays(state)
        x1 = q - qd
        eta = (p - k0) * x1 if eta is None else ramp_observer_step(eta, x1_prev, x1, p, k0, dt)
        x2h = eta + k0 * x1
        dq_hat = dqd - p * x1 + x2h
        v_r, a_r = dqd - p * x1, ddqd - p * (dq_hat - dqd)
        tau = nominal.passivity(q, dq_hat, v_r, a_r) - 3.6 * x2h
        i_des = tau / kt0
        di = np.zeros(1) if i_prev is None else (i_des - i_prev) / dt
        expected = mot.R * current + kb0 * dq_hat + mot.L * di - 10.0 * (current - i_des)
        np.testing.assert_allclose(rled_step(ctrl, t, state), expected, rtol=1e-10, atol=1e-9)
        close(ctrl.signals["current_des"], i_des)
        close(ctrl.signals["e"], -x1)
        close(ctrl.signals["dq_hat"], dq_hat)
        close(ctrl.signals["current_error"], current - i_des)
        x1_prev, i_prev = x1, i_des


def test_rled_adaptive_backstepping_first_step_is_eq_13_and_19():
    """seed 004 eq. (13), (17)-(19) at the first sample (estimates nominal, x̂̄2 = p x̄1):
    I* = Θ_T0 w − k1 x̂̄2, w = Y_d θ0, v = R0 I + N K_B0 (q̇_d − p x̄1) + L0 İ*_c − k2 (I − I*),
    İ*_c = −γ2 x̂̄2 w² + Θ_T0 (ẏ0 − γ1 Y_dG Y_dGᵀ x̂̄2).

    ẏ0 (the time derivative of Y(q_d, q̇_d, q̈_d) θ0) is exact here, from Pinocchio's RNEA derivatives;
    the controller takes a central difference with h = 1e-6 s, whose rounding (≈ eps/h relative)
    sets the 1e-8 tolerance of the voltage.
    """
    import pinocchio as pin

    gains = {
        "kind": "rled_adaptive_backstepping",
        "p": 10.0,
        "k0": 200.0,
        "k1": 4.0,
        "k2": 10.0,
        "gamma1": 20.0,
        "gamma2": 2.0,
        "gamma3": 5.0,
    }
    exp, ctrl = controller(rled_spec(gains))
    mot = exp.nominal_motors
    kt0, kb0 = mot.gear * mot.K_T, mot.gear * mot.K_B
    q, _, qd, dqd, ddqd, dddqd, current = arrays(RLED_STATES[0])
    theta0, G = exp.nominal.theta, exp.uncertainty.parameters.generators
    x1 = q - qd
    x2h = 10.0 * x1
    Yd = joint_torque_regressor(exp.robot, qd, dqd, ddqd)
    w = Yd @ theta0
    nominal = Model(exp.robot, theta0)
    close(w, nominal.inverse_dynamics(qd, dqd, ddqd))
    i_des = w / kt0 - 4.0 * x2h
    dtau_dq, dtau_dv, _ = pin.computeRNEADerivatives(nominal.model, nominal.data, qd, dqd, ddqd)
    dy0 = (
        dtau_dq @ dqd
        + dtau_dv @ ddqd
        + nominal.M(qd) @ dddqd
        + nominal.viscous * ddqd
        + nominal.coulomb
        / exp.robot.coulomb_velocity_scale
        / np.cosh(dqd / exp.robot.coulomb_velocity_scale) ** 2
        * ddqd
    )
    YdG = Yd @ G
    dw = dy0 - 20.0 * YdG @ (YdG.T @ x2h)
    di_c = -2.0 * x2h * w * w + dw / kt0
    expected = mot.R * current + kb0 * (dqd - 10.0 * x1) + mot.L * di_c - 10.0 * (current - i_des)
    command = rled_step(ctrl, 0.0, RLED_STATES[0])
    close(ctrl.signals["current_des"], i_des)
    np.testing.assert_allclose(command, expected, rtol=1e-8)
    close(ctrl.signals["theta_hat"], theta0)


def test_current_loop_is_the_pi_cascade_of_seed_004_eq_2_3():
    """seed 004 eq. (2)-(3) cascade: I* = τ/(N K_T0), v = R0 I* + N K_B0 q̇ + kp (I* − I) + ki ∫(I* − I)."""
    gains = {
        "kind": "pd",
        "kp": 50.0,
        "kd": 5.0,
        "gravity_compensation": True,
        "current_loop": {"kp": 5.0, "ki": 300.0},
    }
    exp, ctrl = controller(rled_spec(gains))
    mot = exp.nominal_motors
    kt0, kb0 = mot.gear * mot.K_T, mot.gear * mot.K_B
    nominal = Model(exp.robot, exp.nominal.theta)
    integral = np.zeros(1)
    for t, (q, _, qd, dqd, ddqd, _, current) in zip([0.0, exp.dt], map(arrays, RLED_STATES)):
        dq = np.array([0.3])
        tau = 50.0 * (qd - q) + 5.0 * (dqd - dq) + nominal.g(q)
        i_des = tau / kt0
        expected = mot.R * i_des + kb0 * dq + 5.0 * (i_des - current) + 300.0 * integral
        close(step(ctrl, t, q, dq, qd, dqd, ddqd, current=current), expected)
        assert np.all(np.abs(expected) < mot.voltage_limit)
        integral = integral + exp.dt * (i_des - current)
    assert np.all(integral != 0)


# -- the logged signals (an interface: run files name them) -------------------------------------

SIGNALS = {
    "ia_id": {"e": (2,), "perturbation_lower": (2,), "perturbation_upper": (2,), "rho_norm": ()},
    "ia_pb": {
        "e": (2,),
        "kappa": (),
        "perturbation_lower": (2,),
        "perturbation_upper": (2,),
        "phi": (),
        "r_norm": (),
        "rho_norm": (),
    },
    "classical_robust": {"e": (2,), "rho": (), "z_norm": ()},
    "r_alpha": {"e": (2,), "r_norm": (), "rho": ()},
    "adaptive_sliding_mode": {"e": (2,), "k_hat": (3,), "r_norm": (), "rho": ()},
    "spong_robust": {"sigma": (2,), "u_r_norm": (), "yts_norm": ()},
    "you_hall": {"c_hat": (3,), "e_s": (2,), "phi_hat": ()},
    "hyperstable": {"u0": (2,), "u0_norm": (), "v": (2,)},
    "slotine_li": {"s": (2,), "theta_hat": (26,)},
    "pd": {"e": (2,)},
    "computed_torque": {"e": (2,)},
}
RLED_SIGNALS = {
    "rled_adaptive_backstepping": {
        "current_des": (1,),
        "current_error": (1,),
        "dq_hat": (1,),
        "e": (1,),
        "electrical_hat": (3,),
        "inv_torque_constant_hat": (1,),
        "theta_hat": (13,),
    },
    "rled_passivity_observer": {"current_des": (1,), "current_error": (1,), "dq_hat": (1,), "e": (1,)},
}
UNITS = {  # the SI units written next to the logged signals (descriptive ones are not pinned)
    "ia_id": {"e": "rad", "rho_norm": "N*m", "perturbation_lower": "N*m", "perturbation_upper": "N*m"},
    "ia_pb": {"e": "rad", "r_norm": "rad/s", "rho_norm": "N*m", "kappa": "s/rad per N*m", "phi": "N*m*s/rad"},
    "classical_robust": {"e": "rad", "rho": "rad/s^2"},
    "r_alpha": {"e": "rad", "r_norm": "rad/s", "rho": "N*m"},
    "adaptive_sliding_mode": {"e": "rad", "r_norm": "rad/s", "rho": "N*m"},
    "spong_robust": {"sigma": "rad/s"},
    "you_hall": {"e_s": "rad/s", "phi_hat": "N*m"},
    "hyperstable": {"u0": "rad/s^2", "u0_norm": "rad/s^2"},
    "slotine_li": {"s": "rad/s"},
    "pd": {"e": "rad"},
    "computed_torque": {"e": "rad"},
    "rled_adaptive_backstepping": {
        "current_des": "A",
        "current_error": "A",
        "dq_hat": "rad/s",
        "e": "rad",
        "inv_torque_constant_hat": "A/(N*m)",
    },
    "rled_passivity_observer": {"current_des": "A", "current_error": "A", "dq_hat": "rad/s", "e": "rad"},
}
FAST_CONSTANTS = {
    "classical_robust": {"samples": 200},
    "r_alpha": {"samples": 200},
    "hyperstable": {"bound_samples": 10},
}


@pytest.mark.parametrize("kind", sorted(SIGNALS))
def test_every_controller_logs_its_named_signals(kind):
    """The names and shapes under /controller (perturbation_* go to /perturbation) of every controller."""
    small = {"payload": {"link": "tool", "mass": [0.0, 0.3]}}
    _, ctrl = controller(spec_for({"kind": kind, **FAST_CONSTANTS.get(kind, {})}, nominal="center", uncertainty=small))
    assert {name: np.shape(buf) for name, buf in ctrl.signals.items()} == SIGNALS[kind]
    units = ctrl.signal_units
    assert set(units) <= set(SIGNALS[kind])
    assert {name: units[name] for name in UNITS[kind]} == UNITS[kind]


@pytest.mark.parametrize("kind", sorted(RLED_SIGNALS))
def test_every_rled_controller_logs_its_named_signals(kind):
    _, ctrl = controller(rled_spec({"kind": kind}))
    assert {name: np.shape(buf) for name, buf in ctrl.signals.items()} == RLED_SIGNALS[kind]
    assert set(ctrl.signal_units) <= set(RLED_SIGNALS[kind])
    assert {name: ctrl.signal_units[name] for name in UNITS[kind]} == UNITS[kind]


def test_the_current_loop_adds_the_desired_current_to_the_inner_signals():
    _, ctrl = controller(rled_spec({"kind": "pd", "current_loop": {"kp": 5.0}}))
    assert {name: np.shape(buf) for name, buf in ctrl.signals.items()} == {"e": (1,), "current_des": (1,)}
