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

from typing import Literal

import numpy as np
from pydantic import Field

from ..schema import PerJoint
from .base import ControllerContext, ControllerParams, Measurement, ReferenceSample, positive_per_joint
from .rled_adaptive_backstepping import HighPassObserver, PositionCurrentVoltageController


class RledPassivityObserverParams(ControllerParams):
    """Gains of `RledPassivityObserver`."""

    kind: Literal["rled_passivity_observer"] = "rled_passivity_observer"
    p: PerJoint = Field(10.0, description="Λ = p of q̇_r = q̇_d − p x̄1, 1/s")
    k0: PerJoint = Field(200.0, description="observer gain k0 of seed 004 eq. (18), 1/s")
    kd: PerJoint = Field(1.8, description="K_D of −K_D x̂̄2, N·m·s/rad")
    k2: PerJoint = Field(10.0, description="current-error feedback of the voltage, V/A")


class RledPassivityObserver(PositionCurrentVoltageController):
    """v = R0 I + N K_B0 q̂̇ + L0 İ* − k2 (I − I*), I* = τ*/(N K_T0), V (seed 004 Fig. 1 comparison)."""

    Params = RledPassivityObserverParams
    description = "passivity-based tracking with the eq. (18) observer, nominal motor model (seed 004 Fig. 1)"

    def __init__(self, params: RledPassivityObserverParams, ctx: ControllerContext) -> None:
        super().__init__(params, ctx)
        n = self.n
        self.p, self.k0, self.kd, self.k2 = positive_per_joint(
            {"p": params.p, "k0": params.k0, "kd": params.kd, "k2": params.k2}, n)
        motors = ctx.motors
        self.R0, self.L0 = motors.R.copy(), motors.L.copy()
        self.kt0, self.kb0 = motors.torque_constant, motors.emf_constant
        self.observer = HighPassObserver(self.p, self.k0, ctx.dt)
        self.nominal = ctx.nominal
        self.x1, self.v_r, self.a_r = np.zeros(n), np.zeros(n), np.zeros(n)
        self.e = self.add_signal("e", (n,))
        self.dq_hat = self.add_signal("dq_hat", (n,))
        self.current_des = self.add_signal("current_des", (n,))
        self.current_error = self.add_signal("current_error", (n,))
        self.signal_units = {"e": "rad", "dq_hat": "rad/s", "current_des": "A", "current_error": "A"}

    def reset(self) -> None:
        """The observer starts at the first sample; no previous I*."""
        self.observer.reset()
        self.state = {"started": False, "current_des_prev": np.zeros(self.n)}

    def compute(self, t: float, meas: Measurement, ref: ReferenceSample) -> None:
        st, x1 = self.state, self.x1
        np.subtract(meas.q, ref.q, out=x1)
        x2h = self.observer.estimate(x1)
        dq_hat = self.dq_hat
        np.subtract(ref.dq, self.p * x1, out=self.v_r)                    # q̇_r
        np.add(self.v_r, x2h, out=dq_hat)                                 # q̂̇
        np.subtract(ref.ddq, self.p * (dq_hat - ref.dq), out=self.a_r)    # q̈_r
        tau = self.nominal.passivity_inverse_dynamics(meas.q, dq_hat, self.v_r, self.a_r) - self.kd * x2h
        current_des = self.current_des
        np.divide(tau, self.kt0, out=current_des)
        prev = st["current_des_prev"]
        di_des = (current_des - prev) / self.ctx.dt if st["started"] else np.zeros(self.n)
        prev[:] = current_des
        st["started"] = True
        np.subtract(meas.current, current_des, out=self.current_error)
        v = self.command
        np.multiply(self.R0, meas.current, out=v)
        v += self.kb0 * dq_hat + self.L0 * di_des - self.k2 * self.current_error
        np.negative(x1, out=self.e)
