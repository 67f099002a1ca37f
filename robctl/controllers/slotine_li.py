"""Slotine & Li's adaptive tracking controller (the adaptive baseline).

Source: the linear parameterisation of seeds/004_7707b4f7c75821ae.txt,
property P3 (M(q) ṙ + C(q, q̇) r + G(q) = Y_M(q, q̇, r, ṙ) Θ_M), used as in
J.-J. E. Slotine and W. Li, "On the adaptive control of robot manipulators",
IJRR 6 (1987) 49-59 (cited by seeds 002 and 003). With q̃ = q − q_d,

    q̇_r = q̇_d − Λ q̃,   s = q̇ − q̇_r = q̃̇ + Λ q̃,
    τ   = Y(q, q̇, q̇_r, q̈_r) θ̂ − K_D s,
    θ̂̇  = −Γ Yᵀ s,

Y the passivity-form regressor of `robctl.bounds.PassivityRegressor`
(friction and armature columns included, so θ̂ is robctl's full parameter
vector). θ̂(0) is the nominal model's θ0. The update is integrated by
explicit Euler at the sampling time; with ``projection: true`` θ̂ is clipped
after each update to the interval hull of the told parameter set
(centre ± Σ|g_i|), robctl's choice of projection (P3 assumes none). The
estimate is logged as ``theta_hat`` (p,).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import Field

from ..bounds import PassivityRegressor
from ..broadcast import non_negative_values
from ..robots import THETA_UNITS
from ..schema import PerJoint
from .base import (
    Controller,
    ControllerContext,
    ControllerParams,
    ControllerTags,
    Measurement,
    ReferenceSample,
    positive_per_joint,
)


class SlidingReference:
    """q̃ = q − q_d, q̇_r = q̇_d − Λq̃, q̈_r = q̈_d − Λq̃̇ and s = q̇ − q̇_r, refilled in place (Slotine & Li 1987).

    The reference velocity of `SlotineLi`, of
    `robctl.controllers.spong_robust.SpongRobust` (seed 002 eq. (5): v, a, σ)
    and of `robctl.controllers.you_hall.YouHall` (seed 000 §2 with Λ = F:
    ė_r, ë_r, e_s).

    Parameters
    ----------
    Lambda : ndarray, shape (n,)
        Diagonal of Λ, 1/s.
    s : ndarray, shape (n,)
        Buffer that receives s, rad/s (the controller's logged signal).

    Attributes
    ----------
    e, de : ndarray, shape (n,)
        q̃ (rad) and q̃̇ (rad/s).
    v, a : ndarray, shape (n,)
        q̇_r (rad/s) and q̈_r (rad/s²).
    """

    def __init__(self, Lambda: np.ndarray, s: np.ndarray) -> None:
        n = Lambda.size
        self.Lambda, self.s = Lambda, s
        self.e, self.de, self.v, self.a = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)

    def update(self, meas: Measurement, ref: ReferenceSample) -> None:
        """Refill the buffers from meas.q, meas.dq and ref.q, ref.dq, ref.ddq."""
        e, de, v, a, lam = self.e, self.de, self.v, self.a, self.Lambda
        np.subtract(meas.q, ref.q, out=e)  # q̃
        np.subtract(meas.dq, ref.dq, out=de)
        np.multiply(lam, e, out=v)
        np.subtract(ref.dq, v, out=v)  # q̇_r = q̇_d − Λq̃
        np.multiply(lam, de, out=a)
        np.subtract(ref.ddq, a, out=a)  # q̈_r = q̈_d − Λq̃̇
        np.subtract(meas.dq, v, out=self.s)  # s = q̇ − q̇_r


class SlotineLiParams(ControllerParams):
    """Gains of `SlotineLi`."""

    kind: Literal["slotine_li"] = "slotine_li"
    Lambda: PerJoint = Field(5.0, description="Λ of q̇_r = q̇_d − Λq̃ (diagonal), 1/s")
    K: PerJoint = Field(20.0, description="K_D of −K_D s, N·m·s/rad")
    gamma: float | list[float] = Field(
        1.0, description="adaptation gain Γ: one value or one per parameter of θ (diagonal)"
    )
    projection: bool = Field(False, description="clip θ̂ to the told set's interval hull")


@dataclass(slots=True)
class SlotineLiState:
    """Per-run state of `SlotineLi`: the estimate θ̂ (p,), updated in place."""

    theta: np.ndarray


class SlotineLi(Controller):
    """τ = Y(q, q̇, q̇_r, q̈_r) θ̂ − K_D s with θ̂̇ = −ΓYᵀs, N·m (Slotine & Li 1987; seed 004 P3)."""

    Params = SlotineLiParams
    tags = ControllerTags(description="Slotine-Li adaptive control on the full parameter vector (seed 004 P3)")

    def __init__(self, params: SlotineLiParams, ctx: ControllerContext) -> None:
        super().__init__(params, ctx)
        n, p = self.n, ctx.robot.n_params
        self.Lambda, self.K = positive_per_joint({"Lambda": params.Lambda, "K": params.K}, n)
        self.gamma = non_negative_values(
            params.gamma, p, "gamma", f"parameter: {', '.join(ctx.robot.param_names[:3])}, …"
        )
        self.theta0 = ctx.nominal.theta.copy()
        Z = ctx.uncertainty.parameters
        self.lower, self.upper = Z.center - Z.radius, Z.center + Z.radius
        self.regressor = PassivityRegressor(ctx.robot)
        self._w, self._ks, self._dtw = np.zeros(p), np.zeros(n), np.zeros(p)
        self.s = self.add_signal("s", (n,), unit="rad/s")
        self.sliding = SlidingReference(self.Lambda, self.s)
        self.theta_hat = self.add_signal("theta_hat", (p,), unit=THETA_UNITS)

    def initial_state(self) -> SlotineLiState:
        """θ̂ = θ0 (projected when asked)."""
        theta = self.theta0.copy()
        if self.params.projection:
            np.clip(theta, self.lower, self.upper, out=theta)
        return SlotineLiState(theta=theta)

    def compute(self, t: float, meas: Measurement, ref: ReferenceSample) -> None:
        sliding = self.sliding
        sliding.update(meas, ref)
        theta = self.state.theta
        Y = self.regressor(meas.q, meas.dq, sliding.v, sliding.a)
        np.dot(Y, theta, out=self.command)
        self.command -= np.multiply(self.K, self.s, out=self._ks)
        self.theta_hat[:] = theta
        w = np.dot(self.s, Y, out=self._w)
        w *= self.gamma
        theta -= np.multiply(w, self.ctx.dt, out=self._dtw)  # θ̂̇ = −ΓYᵀs
        if self.params.projection:
            np.clip(theta, self.lower, self.upper, out=theta)
