r"""Passivity-based observer controller for motor-driven robots (the comparison of seed 004, Fig. 1).

Source: seeds/004_7707b4f7c75821ae.txt §IV, Fig. 1 compares the adaptive
controller with "a passivity based observer"; the seed gives no equations
for it, only (end of §I and §III) that with the electromechanical model
known "a simple linear time-varying observer-based compensator" using q and
I alone can be built. robctl's reconstruction: the passivity-based
(Slotine–Li / Paden–Panja) tracking law on the nominal model, fed by the
velocity observer of eq. (18), backstepped through the nominal motor model
eq. (2)-(3); no adaptation. With x̄1 = q − q_d (seed eq. (9))::

    x̂̄2 = η + k0 x̄1,  η̇ = (p k0 − k0²) x̄1 − k0 η                 (18)
    q̂̇ = q̇_d − p x̄1 + x̂̄2                                       (observed velocity)
    q̇_r = q̇_d − p x̄1,   q̈_r = q̈_d − p (q̂̇ − q̇_d)
    τ* = M0(q) q̈_r + C0(q, q̂̇) q̇_r + g0(q) + f0(q̂̇) − K_D x̂̄2      (passive error system, cf. (10))
    I* = τ* / (N K_T0)                                            (3)
    v  = R0 I + N K_B0 q̂̇ + L0 İ* − k2 (I − I*)                   (2) + current feedback

İ* is the backward difference of I* over one sample (zero at the first);
the passivity-based torque is `robctl.robots.Dynamics.passivity_inverse_dynamics`
of the nominal model (the form of seed 001 eq. (23)). Measurements: q and I
only (``measures``); q̇ reaches the controller as NaN.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import pinocchio as pin
from pydantic import Field

from ..kernels.friction import InPlaceFriction
from ..schema import PerJoint
from .base import ControllerContext, ControllerParams, Measurement, ReferenceSample, positive_per_joint
from .rled_adaptive_backstepping import HighPassObserver, ObserverState, PositionCurrentVoltageController


class RledPassivityObserverParams(ControllerParams):
    """Gains of `RledPassivityObserver`."""

    kind: Literal["rled_passivity_observer"] = "rled_passivity_observer"
    p: PerJoint = Field(10.0, description="Λ = p of q̇_r = q̇_d − p x̄1, 1/s")
    k0: PerJoint = Field(200.0, description="observer gain k0 of seed 004 eq. (18), 1/s")
    kd: PerJoint = Field(1.8, description="K_D of −K_D x̂̄2, N·m·s/rad")
    k2: PerJoint = Field(10.0, description="current-error feedback of the voltage, V/A")


@dataclass(slots=True)
class RledPassivityObserverState:
    """Per-run state of `RledPassivityObserver`: the observer's, and I* of the last sample (n,) A."""

    observer: ObserverState
    current_des_prev: np.ndarray
    started: bool = False


class RledPassivityObserver(PositionCurrentVoltageController):
    """v = R0 I + N K_B0 q̂̇ + L0 İ* − k2 (I − I*), I* = τ*/(N K_T0), V (seed 004 Fig. 1 comparison)."""

    Params = RledPassivityObserverParams
    tags = PositionCurrentVoltageController.tags.replace(
        description="passivity-based tracking with the eq. (18) observer, nominal motor model (seed 004 Fig. 1)"
    )

    def __init__(self, params: RledPassivityObserverParams, ctx: ControllerContext) -> None:
        super().__init__(params, ctx)
        n = self.n
        self.p, self.k0, self.kd, self.k2 = positive_per_joint(
            {"p": params.p, "k0": params.k0, "kd": params.kd, "k2": params.k2}, n
        )
        motors = ctx.motors
        self.R0, self.L0 = motors.R.copy(), motors.L.copy()
        self.kt0, self.kb0 = motors.torque_constant, motors.emf_constant
        self.observer = HighPassObserver(self.p, self.k0, ctx.dt)
        self.nominal = ctx.nominal
        self.x1, self.v_r, self.a_r = np.zeros(n), np.zeros(n), np.zeros(n)
        self.e = self.add_signal("e", (n,), unit="rad")
        self.dq_hat = self.add_signal("dq_hat", (n,), unit="rad/s")
        self.current_des = self.add_signal("current_des", (n,), unit="A")
        self.current_error = self.add_signal("current_error", (n,), unit="A")
        self._tau, self._tmp, self._di_des = np.zeros(n), np.zeros(n), np.zeros(n)
        self._terms = np.zeros(n)
        self._M, self._M_parts = np.zeros((n, n)), np.zeros((2, n, n))
        self._upper = np.triu(np.ones((n, n), dtype=bool))
        self._strict_lower = np.tril(np.ones((n, n), dtype=bool), -1)
        self._friction = InPlaceFriction(ctx.nominal)

    def initial_state(self) -> RledPassivityObserverState:
        """The observer starts at the first sample; no previous I*."""
        return RledPassivityObserverState(observer=self.observer.initial_state(), current_des_prev=np.zeros(self.n))

    def compute(self, t: float, meas: Measurement, ref: ReferenceSample) -> None:
        st, x1, tmp = self.state, self.x1, self._tmp
        np.subtract(meas.q, ref.q, out=x1)
        x2h = self.observer.estimate(x1, st.observer)
        dq_hat = self.dq_hat
        np.subtract(ref.dq, np.multiply(self.p, x1, out=tmp), out=self.v_r)  # q̇_r
        np.add(self.v_r, x2h, out=dq_hat)  # q̂̇
        np.subtract(dq_hat, ref.dq, out=tmp)
        np.subtract(ref.ddq, np.multiply(self.p, tmp, out=tmp), out=self.a_r)  # q̈_r
        tau = self._passivity_torque(meas.q, dq_hat)
        tau -= np.multiply(self.kd, x2h, out=tmp)
        current_des = self.current_des
        np.divide(tau, self.kt0, out=current_des)
        prev, di_des = st.current_des_prev, self._di_des
        if st.started:
            np.subtract(current_des, prev, out=di_des)
            di_des /= self.ctx.dt
        else:
            di_des[:] = 0.0
        prev[:] = current_des
        st.started = True
        np.subtract(meas.current, current_des, out=self.current_error)
        v, terms = self.command, self._terms
        np.multiply(self.R0, meas.current, out=v)
        np.multiply(self.kb0, dq_hat, out=terms)  # N K_B0 q̂̇ + L0 İ* − k2 (I − I*)
        terms += np.multiply(self.L0, di_des, out=tmp)
        terms -= np.multiply(self.k2, self.current_error, out=tmp)
        v += terms
        np.negative(x1, out=self.e)

    def _passivity_torque(self, q: np.ndarray, dq_hat: np.ndarray) -> np.ndarray:
        """M0(q) q̈_r + C0(q, q̂̇) q̇_r + g0(q) + f0(q̂̇) (n,) N·m into a buffer.

        The operations of `robctl.robots.Dynamics.passivity_inverse_dynamics`
        in the same order (M symmetrised from its upper triangle), without temporaries.
        """
        nominal, tau, tmp, M = self.nominal, self._tau, self._tmp, self._M
        crba = pin.crba(nominal.model, nominal.data, q)
        upper, lower = self._M_parts
        upper.fill(0.0)
        np.copyto(upper, crba, where=self._upper)  # triu(M)
        lower.fill(0.0)
        np.copyto(lower, crba.T, where=self._strict_lower)  # triu(M, 1).T
        np.add(upper, lower, out=M)
        C = pin.computeCoriolisMatrix(nominal.model, nominal.data, q, dq_hat)
        np.matmul(M, self.a_r, out=tau)
        tau += np.matmul(C, self.v_r, out=tmp)
        tau += pin.computeGeneralizedGravity(nominal.model, nominal.data, q)
        tau += self._friction(dq_hat)
        return tau
