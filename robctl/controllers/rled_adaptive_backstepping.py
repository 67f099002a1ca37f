r"""Observer-based adaptive backstepping for motor-driven robots, from q and I only.

Source: seeds/004_7707b4f7c75821ae.txt (Trusca, Lazea, Dobra), §III-A,
eq. (9)-(19), for the RLED plant of eq. (1)-(3)
(M q̈ + C q̇ + G = τ + d₁, L İ + R I + K_B q̇ = v + d₂, τ = K_T I); the
integration-by-parts structure follows the cited Su & Stepanenko /
desired-compensation designs. Several equations of the seed are garbled in
the OCR; what follows is robctl's reconstruction, derived here.

Errors (seed eq. (9)-(11); note x̄1 = q − q_d, the opposite sign of robctl's
logged ``e = q_d − q``)::

    x̄1 = q − q_d,   x̄2 = p x̄1 + ẋ̄1 (not measurable),   x̄3 = I − I*

With τ = K I (K = N K_T, the link-side torque constant, N the gear ratio;
K_B likewise stands for N K_B) the mechanics read
M ẋ̄2 = −C x̄2 − F + K I + d₁ (eq. (10)), and F is approximated by the
desired-compensation regressor Y_d = Y(q_d, q̇_d, q̈_d) (robctl's joint
torque regressor with friction and armature columns). Θ_M is restricted to
the told parameter set: Θ_M = θ0 + G δ, θ0 the nominal parameters, G the
zonotope generators, so the mechanical unknowns are the k coefficients δ and
Y_d Θ_M = y0 + Y_dG δ (below "Y_d" is Y_dG (n, k) and y0 = Y_d θ0). The
unknowns are then exactly δ (k), Θ_T = K⁻¹ (n, diagonal) and
Θ_E = [R, K_B, L] (3n): "as many estimates as unknown parameters".

Velocity observer (eq. (18), a high-pass filter of x̄1)::

    η̇ = (p k0 − k0²) x̄1 − k0 η,   x̂̄2 = η + k0 x̄1

so that x̂̄2 = k0/(s + k0) · x̄2 and, exactly, d/dt x̂̄2 = k0 ē2 with
ē2 = x̄2 − x̂̄2. robctl discretises it exactly for a held x̄1
ramp-invariantly (exact for x̄1 linear between samples) and starts it at
x̂̄2(0) = p x̄1(0) (i.e. assumes q̇(0) = q̇_d(0)).

Parameter estimates (eq. (13), (15), (16)). The seed integrates "auxiliary"
estimates Θ̂_M, Θ̂_T by (15), (16) and corrects them by
Ψ_M = 2γ1 Y_dᵀ x̄1 and Ψ_T = 2γ2 diag(x̄1) w; robctl uses the corrected
values everywhere (the seed's (13) writes (Θ̂_T − Ψ_T) but a bare Y_dΘ̂_M;
reading it as Y_d(Θ̂_M − Ψ_M) is what makes the estimate error of the
Lyapunov function W the one that is adapted — a bare Θ̂_M would add the
positive position feedback +2γ1 Y_dY_dᵀx̄1)::

    δ̌ = δ̂ − 2γ1 Y_dᵀ x̄1,      w = y0 + Y_d δ̌                    (desired torque)
    Θ̌_T = Θ̂_T − 2γ2 diag(x̄1) w
    I* = Θ̌_T w − k1 x̂̄2                                          (13)
    δ̂̇ = γ1 (2 Ẏ_dᵀ x̄1 − 2 Y_dᵀ p x̄1 + Y_dᵀ x̂̄2)                 (15)
    Θ̂̇_T = γ2 [ diag(x̂̄2 − 2p x̄1) w + 2 diag(x̄1) ẇ_c ]          (16)

Differentiating, with ẋ̄1 = x̄2 − p x̄1: δ̌̇ = −γ1 Y_dᵀ(x̄2 + ē2) exactly
— the gradient law of W (whose terms ½x̄2ᵀMx̄2 + ½ē2ᵀMē2 give the
x̄2 + ē2), realised without q̇. Likewise Θ̌̇_T = −γ2 diag(x̄2 + ē2) w
+ 2γ2 diag(x̄1)(ẇ_c − ẇ), where ẇ = ẏ0 + Ẏ_dδ̌ + Y_dδ̌̇ needs the
unmeasurable x̄2 through δ̌̇; robctl uses its certainty-equivalent value
ẇ_c = ẏ0 + Ẏ_dδ̌ − γ1 Y_dY_dᵀx̂̄2 (x̄2 → x̂̄2, ē2 → 0). The residual
−4γ1γ2 diag(x̄1) Y_dY_dᵀ ē2 is quadratic in the errors: the reason the
seed claims only local stability. (The seed's (16) instead multiplies the
uncorrected Θ̂_M; the term structure — (−2p x̄1 + x̂̄2) w, x̄1 Ẏ_d, x̄1 Y_d
× (15) — is the same.)

Voltage (eq. (12), (14), (17), (19)). L ẋ̄3 = −R I − K_B q̇ − L İ* + v + d₂
with K_B q̇ = K_B(q̇_d − p x̄1) + K_B x̄2. İ* splits into a computable part
İ*_c = Θ̌̇_T,c ∘ w + Θ̌_T ∘ ẇ_c (Θ̌̇_T,c = −γ2 diag(x̂̄2) w) and terms in
x̄2, ē2 (among them −k1 d/dt x̂̄2 = −k1 k0 ē2) that stay as perturbations,
as in the seed's (14). Hence the linear parameterisation of (14)::

    Y_E Θ_E = R ∘ I + K_B ∘ (q̇_d − p x̄1) + L ∘ İ*_c
    v = Y_E Θ̂_E − k2 x̄3                                          (19)
    Θ̂̇_E = −γ3 Y_Eᵀ x̄3                                           (17)

The seed writes the feedback gain of (19) as k1 and the update gain of
(17) as γ3/k1²; their units differ from (13)'s k1, so robctl has a separate
``k2`` (V/A) and folds 1/k1² into ``gamma3``. With ``projection: true``
(robctl's choice; the seed mentions "the standard projection" for
unbounded disturbances) the corrected estimates are kept inside the told
set: θ0 + Gδ̌ in the zonotope's box of coefficients (δ̌ unbounded when the
nominal model lies outside the set), Θ̌_T ∈ [1/K_max, 1/K_min], Θ̂_E in the
motor box.
All updates are explicit Euler at the sampling time; Ẏ_d is the central
difference of Y along the reference (q_d, q̇_d, q̈_d) in the direction
(q̇_d, q̈_d, q⃛_d).

Measurements: q and I only (``measures``); q̇ reaches the controller as NaN.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from pydantic import Field

from ..broadcast import non_negative_values
from ..robots import THETA_UNITS
from ..schema import PerJoint
from .base import (
    CapabilityTags,
    Controller,
    ControllerContext,
    ControllerParams,
    ControllerTags,
    Measurement,
    ReferenceSample,
    positive_per_joint,
)

#: Time step of the central difference giving Ẏ_d along the reference, s.
REGRESSOR_DIFF_STEP_S = 1e-6


@dataclass(slots=True)
class ObserverState:
    """Per-run state of a `HighPassObserver`: η (n,), x̄1 of the last sample (n,) rad, started."""

    eta: np.ndarray
    x1_prev: np.ndarray
    started: bool = False


class HighPassObserver:
    """x̂̄2 = η + k0 x̄1 with η̇ = (p k0 − k0²) x̄1 − k0 η: seed 004 eq. (18).

    Discretised ramp-invariantly: exact when x̄1 is linear between samples
    (a zero-order hold would lag by half a sample, an error k0·dt/2·|ẋ̄1|).
    Starts at x̂̄2 = p x̄1 (ẋ̄1(0) assumed zero). The observer holds its
    constants and scratch buffers; its per-run state is an `ObserverState`
    (`initial_state`) that the controller keeps in its own state.

    Parameters
    ----------
    p, k0 : ndarray, shape (n,)
        Filtered-error gain and observer gain, 1/s.
    dt : float
        Sampling time, s.
    """

    def __init__(self, p: np.ndarray, k0: np.ndarray, dt: float) -> None:
        self.p, self.k0 = p, k0
        a = np.exp(-k0 * dt)
        c = p * k0 - k0 * k0
        i0 = (1.0 - a) / k0  # ∫₀^dt e^{−k0(dt−τ)} dτ
        i1 = (dt / k0 - (1.0 - a) / k0**2) / dt  # ∫₀^dt e^{−k0(dt−τ)} τ dτ / dt
        self.a, self.b_prev, self.b_new = a, c * (i0 - i1), c * i1
        self.p_minus_k0 = p - k0
        self.out = np.zeros(p.size)
        self._input = np.zeros(p.size)

    def initial_state(self) -> ObserverState:
        """A fresh state: the next `estimate` starts the observer."""
        return ObserverState(eta=np.zeros(self.p.size), x1_prev=np.zeros(self.p.size))

    def estimate(self, x1: np.ndarray, state: ObserverState) -> np.ndarray:
        """x̂̄2 (n,) rad/s at the sample where x̄1 = x1 (n,) rad (buffer, valid until the next call)."""
        eta = state.eta
        if state.started:
            eta *= self.a
            u = np.multiply(self.b_prev, state.x1_prev, out=self._input)  # b_prev x̄1[k−1] + b_new x̄1[k]
            u += np.multiply(self.b_new, x1, out=self.out)
            eta += u
        else:
            np.multiply(self.p_minus_k0, x1, out=eta)
            state.started = True
        state.x1_prev[:] = x1
        np.multiply(self.k0, x1, out=self.out)
        self.out += eta
        return self.out


class PositionCurrentVoltageController(Controller):
    """Base of seed 004's controllers: an armature voltage, V, from link position q and current I only."""

    tags = ControllerTags(capability=CapabilityTags(command_kind="voltage", measures=("q", "current")))


class RledAdaptiveBacksteppingParams(ControllerParams):
    """Gains of `RledAdaptiveBackstepping` (seed 004 §III-A)."""

    kind: Literal["rled_adaptive_backstepping"] = "rled_adaptive_backstepping"
    p: PerJoint = Field(10.0, description="filtered-error gain p of x̄2 = p x̄1 + ẋ̄1, 1/s")
    k0: PerJoint = Field(200.0, description="observer gain k0 of eq. (18), 1/s")
    k1: PerJoint = Field(2.0, description="damping of the desired current, eq. (13), A·s/rad")
    k2: PerJoint = Field(10.0, description="current-error feedback of the voltage, eq. (19), V/A")
    gamma1: float | list[float] = Field(
        1.0, description="mechanical adaptation γ1, one or one per generator of the told parameter set"
    )
    gamma2: float = Field(1.0, ge=0, description="adaptation γ2 of Θ_T = 1/K_T")
    gamma3: float | list[float] = Field(1.0, description="electrical adaptation γ3: one, or three (for R, K_B, L)")
    projection: bool = Field(True, description="keep the estimates in the told set")


@dataclass(slots=True)
class RledAdaptiveBacksteppingState:
    """Per-run state of `RledAdaptiveBackstepping`: the observer's, and the estimates' auxiliary states.

    ``delta`` (k,) is δ̂ (the mechanical estimate's coordinates), ``theta_t``
    (n,) Θ̂_T, A/(N·m), ``theta_e`` (3n,) Θ̂_E (R, N K_B, L); ``started``
    once the auxiliary states were initialised at the first sample.
    """

    observer: ObserverState
    delta: np.ndarray
    theta_t: np.ndarray
    theta_e: np.ndarray
    started: bool = False


class RledAdaptiveBackstepping(PositionCurrentVoltageController):
    """v = Y_E Θ̂_E − k2 x̄3 tracking I* = Θ̌_T w − k1 x̂̄2, V (seed 004 eq. (13)-(19), from q and I)."""

    Params = RledAdaptiveBacksteppingParams
    tags = PositionCurrentVoltageController.tags.replace(
        description="adaptive backstepping for DC-motor-driven robots from q and I (seed 004 §III-A)",
        logging={"constant_units": {"n_estimates": "count", "observer_pole_per_s": "1/s"}},
    )

    def __init__(self, params: RledAdaptiveBacksteppingParams, ctx: ControllerContext) -> None:
        super().__init__(params, ctx)
        n = self.n
        self.p, self.k0, self.k1, self.k2 = positive_per_joint(
            {"p": params.p, "k0": params.k0, "k1": params.k1, "k2": params.k2}, n
        )
        Z = ctx.uncertainty.parameters
        self.G, self.theta0 = Z.generators, ctx.nominal.theta.copy()
        self.gamma1 = non_negative_values(params.gamma1, Z.k, "gamma1", "generator")
        self.gamma2 = params.gamma2
        self.gamma3 = np.repeat(non_negative_values(params.gamma3, 3, "gamma3", "motor parameter: R, K_B, L"), n)
        motors = ctx.motors
        self.theta_e0 = np.concatenate([motors.R, motors.emf_constant, motors.L])
        self.inv_kt0 = 1.0 / motors.torque_constant
        self._bounds(ctx)
        self.observer = HighPassObserver(self.p, self.k0, ctx.dt)
        self.regressor = ctx.robot.regressor()
        self._buffers(n, Z.k, ctx.robot.n_params)

    def _bounds(self, ctx: ControllerContext) -> None:
        box, motors = ctx.uncertainty.motors, ctx.motors
        if box is None:
            lower, upper = motors.vector(), motors.vector()
        else:
            lower, upper = box.lower, box.upper
        n, gear = self.n, motors.gear
        R, L, K_B, K_T = (slice(i * n, (i + 1) * n) for i in range(4))
        self.theta_t_bounds = (1.0 / (gear * upper[K_T]), 1.0 / (gear * lower[K_T]))
        # δ is measured from θ0 = centre + G δ0: the set is δ ∈ [−1 − δ0, 1 − δ0] (unbounded if θ0 ∉ set)
        d0 = ctx.uncertainty.parameters.coefficients(self.theta0)
        k = self.G.shape[1]
        self.delta_bounds = (-1.0 - d0, 1.0 - d0) if d0 is not None else (np.full(k, -np.inf), np.full(k, np.inf))
        self.theta_e_bounds = (
            np.concatenate([lower[R], gear * lower[K_B], lower[L]]),
            np.concatenate([upper[R], gear * upper[K_B], upper[L]]),
        )

    def _buffers(self, n: int, k: int, p: int) -> None:
        """Every array `compute` writes, allocated once (the step makes no temporaries but Pinocchio's)."""
        dt = self.ctx.dt
        # gains folded with their constant factors (the same floating-point values as in the formulas)
        self._two_g1, self._neg_g1, self._dt_g1 = 2.0 * self.gamma1, -self.gamma1, dt * self.gamma1
        self._two_g2, self._neg_g2, self._dt_g2 = 2.0 * self.gamma2, -self.gamma2, dt * self.gamma2
        self._dt_g3, self._two_p = dt * self.gamma3, 2.0 * self.p
        self.x1 = np.zeros(n)
        self.w, self.dw = np.zeros(n), np.zeros(n)
        self.Yd, self.dYd = np.zeros((n, k)), np.zeros((n, k))
        self.y0, self.dy0 = np.zeros(n), np.zeros(n)
        self.delta_used = np.zeros(k)
        self.y_e = np.zeros(3 * n)
        self._psi_m, self._yd_x2h, self._ddelta_c = np.zeros(k), np.zeros(k), np.zeros(k)
        self._k_work, self._k_work2 = np.zeros(k), np.zeros(k)
        self._psi_t, self._theta_t, self._dtheta_t, self._n_work = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
        self._free, self._clamped = np.ones(n, dtype=bool), np.zeros(n, dtype=bool)
        self._rate, self._emf_term = np.zeros(n), np.zeros(n)
        self._theta_e_step = np.zeros(3 * n)
        self._theta_e_step_rows = self._theta_e_step.reshape(3, n)  # rows R, K_B, L
        self._shifted = np.zeros((6, n))  # reference ± h·(q̇_d, q̈_d, q⃛_d) for Ẏ_d
        self._Y_plus = np.zeros((n, p))
        self.e = self.add_signal("e", (n,), unit="rad")
        self.dq_hat = self.add_signal("dq_hat", (n,), unit="rad/s")
        self.current_des = self.add_signal("current_des", (n,), unit="A")
        self.current_error = self.add_signal("current_error", (n,), unit="A")
        self.theta_hat = self.add_signal("theta_hat", (p,), unit=THETA_UNITS)
        self.inv_torque_constant_hat = self.add_signal("inv_torque_constant_hat", (n,), unit="A/(N*m)")
        self.electrical_hat = self.add_signal("electrical_hat", (3 * n,), unit="[ohm]*n, [V*s/rad]*n, [H]*n")

    def initial_state(self) -> RledAdaptiveBacksteppingState:
        """Estimates at the nominal values; the observer and the auxiliary states start at the first sample."""
        return RledAdaptiveBacksteppingState(
            observer=self.observer.initial_state(),
            delta=np.zeros(self.G.shape[1]),
            theta_t=self.inv_kt0.copy(),
            theta_e=self.theta_e0.copy(),
        )

    def _desired_regressor(self, ref: ReferenceSample) -> None:
        """Y_dG, y0 and their time derivatives along the reference (into buffers)."""
        Yf = self.regressor(ref.q, ref.dq, ref.ddq)
        np.dot(Yf, self.G, out=self.Yd)
        np.dot(Yf, self.theta0, out=self.y0)
        h, s = REGRESSOR_DIFF_STEP_S, self._shifted
        q_p, dq_p, ddq_p, q_m, dq_m, ddq_m = s
        for x, dx, plus, minus in (
            (ref.q, ref.dq, q_p, q_m),
            (ref.dq, ref.ddq, dq_p, dq_m),
            (ref.ddq, ref.dddq, ddq_p, ddq_m),
        ):
            np.multiply(dx, h, out=minus)  # h·ẋ
            np.add(x, minus, out=plus)  # x + h·ẋ
            np.subtract(x, minus, out=minus)  # x − h·ẋ
        Yp = self._Y_plus
        Yp[:] = self.regressor(q_p, dq_p, ddq_p)
        Yp -= self.regressor(q_m, dq_m, ddq_m)
        Yp /= 2.0 * h
        np.dot(Yp, self.G, out=self.dYd)
        np.dot(Yp, self.theta0, out=self.dy0)

    def compute(self, t: float, meas: Measurement, ref: ReferenceSample) -> None:
        st, x1, Yd, w, n, work = self.state, self.x1, self.Yd, self.w, self.n, self._n_work
        np.subtract(meas.q, ref.q, out=x1)
        x2h = self.observer.estimate(x1, st.observer)
        self._desired_regressor(ref)
        psi_m = np.multiply(self._two_g1, np.dot(Yd.T, x1, out=self._psi_m), out=self._psi_m)  # Ψ_M
        if not st.started:  # auxiliary states such that the corrected estimates start nominal
            st.delta += psi_m
            st.theta_t += np.multiply(self._two_g2 * x1, self.y0, out=work)
            st.started = True
        delta = self.delta_used
        np.subtract(st.delta, psi_m, out=delta)  # δ̌ = δ̂ − Ψ_M
        if self.params.projection:  # project the corrected estimate, move the auxiliary with it
            np.clip(delta, *self.delta_bounds, out=delta)
            np.add(delta, psi_m, out=st.delta)
        np.add(self.y0, np.dot(Yd, delta, out=work), out=w)  # w = y0 + Y_d δ̌
        psi_t = np.multiply(x1, self._two_g2, out=self._psi_t)  # Ψ_T = 2γ2 x̄1 ∘ w
        psi_t *= w
        theta_t = np.subtract(st.theta_t, psi_t, out=self._theta_t)  # Θ̌_T = Θ̂_T − Ψ_T
        if self.params.projection:
            lo, hi = self.theta_t_bounds
            free = np.greater(theta_t, lo, out=self._free)
            free &= np.less(theta_t, hi, out=self._clamped)
            np.logical_not(free, out=self._clamped)
            np.clip(theta_t, lo, hi, out=theta_t)
            np.add(theta_t, psi_t, out=st.theta_t)
        current_des = self.current_des
        np.multiply(theta_t, w, out=current_des)
        current_des -= np.multiply(self.k1, x2h, out=work)  # (13)
        x3 = np.subtract(meas.current, current_des, out=self.current_error)  # x̄3
        # computable part of dI*/dt (x̄2 -> x̂̄2, ē2 -> 0)
        yd_x2h = np.dot(Yd.T, x2h, out=self._yd_x2h)
        ddelta_c = np.multiply(self._neg_g1, yd_x2h, out=self._ddelta_c)
        np.add(self.dy0, np.dot(self.dYd, delta, out=work), out=self.dw)
        self.dw += np.dot(Yd, ddelta_c, out=work)  # ẇ_c
        dtheta_t_c = np.multiply(x2h, self._neg_g2, out=self._dtheta_t)
        dtheta_t_c *= w
        if self.params.projection:
            np.copyto(dtheta_t_c, 0.0, where=self._clamped)  # frozen where Θ̌_T is clamped
        di_des = dtheta_t_c  # İ*_c, in place
        di_des *= w
        di_des += np.multiply(theta_t, self.dw, out=work)
        y_e, theta_e = self.y_e, st.theta_e
        y_e[:n], y_e[2 * n :] = meas.current, di_des
        y_dq = y_e[n : 2 * n]
        np.multiply(self.p, x1, out=y_dq)
        np.subtract(ref.dq, y_dq, out=y_dq)
        v, emf = self.command, self._emf_term
        np.multiply(theta_e[:n], y_e[:n], out=v)  # Y_E Θ̂_E
        np.multiply(theta_e[n : 2 * n], y_dq, out=emf)
        emf += np.multiply(theta_e[2 * n :], y_e[2 * n :], out=work)
        v += emf
        v -= np.multiply(self.k2, x3, out=work)  # (19)
        self._log(x1, x2h, ref, delta, theta_t, theta_e)
        self._update(x1, x2h, yd_x2h, w, x3, theta_e)

    def _update(
        self, x1: np.ndarray, x2h: np.ndarray, yd_x2h: np.ndarray, w: np.ndarray, x3: np.ndarray, theta_e: np.ndarray
    ) -> None:
        """Explicit-Euler step of (15), (16), (17); ``yd_x2h`` is Y_dᵀ x̂̄2 (k,)."""
        st, Yd, work, k_work = self.state, self.Yd, self._n_work, self._k_work
        step = np.dot(self.dYd.T, x1, out=k_work)  # (15)
        step *= 2.0
        px1 = np.dot(Yd.T, np.multiply(self.p, x1, out=work), out=self._k_work2)
        px1 *= 2.0
        step -= px1
        step += yd_x2h
        step *= self._dt_g1
        st.delta += step
        rate = np.multiply(self._two_p, x1, out=self._rate)  # (16)
        np.subtract(x2h, rate, out=rate)
        rate *= w
        two_x1 = np.multiply(x1, 2.0, out=work)
        two_x1 *= self.dw
        rate += two_x1
        rate *= self._dt_g2
        st.theta_t += rate
        change = np.multiply(self._dt_g3, self.y_e, out=self._theta_e_step)  # (17)
        self._theta_e_step_rows *= x3  # x̄3 once for each of R, K_B, L
        theta_e -= change
        if self.params.projection:
            np.clip(theta_e, *self.theta_e_bounds, out=theta_e)

    def _log(
        self,
        x1: np.ndarray,
        x2h: np.ndarray,
        ref: ReferenceSample,
        delta: np.ndarray,
        theta_t: np.ndarray,
        theta_e: np.ndarray,
    ) -> None:
        np.negative(x1, out=self.e)
        np.subtract(x2h, np.multiply(self.p, x1, out=self._n_work), out=self.dq_hat)
        self.dq_hat += ref.dq
        np.dot(self.G, delta, out=self.theta_hat)
        self.theta_hat += self.theta0
        self.inv_torque_constant_hat[:] = theta_t
        self.electrical_hat[:] = theta_e

    def constants(self) -> dict[str, Any]:
        """The number of adapted parameters (k + n + 3n) and the observer pole."""
        return {"n_estimates": int(self.G.shape[1] + 4 * self.n), "observer_pole_per_s": self.k0.copy()}
