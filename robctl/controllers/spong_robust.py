"""Spong's (1992) regressor-based robust tracking controller.

Source: seeds/002_116e717fbd0db67c.txt (Zenieh & Corless), §5, eq. (11),
restating M. W. Spong, "On the robust control of robot manipulators", IEEE
TAC 37 (1992) 1782-1786. With the tracking error q̃ = q − q_d (seed 002,
eq. (5)),

    v = q̇_d − Λ q̃,   a = v̇ = q̈_d − Λ (q̇ − q̇_d),   σ = q̇ − v = (q̇ − q̇_d) + Λ q̃,
    u = Y(q, q̇, v, a) (θ0 + u_r) − K σ                                  (11)
    u_r = −ρ Yᵀσ / ‖Yᵀσ‖   if ‖Yᵀσ‖ > ε,    u_r = −(ρ/ε) Yᵀσ   otherwise,

where Y(q, q̇, v, a) θ = M(q) a + C(q, q̇) v + g(q) + f(q̇) is the regressor of
the passivity form (linear parameterisation, property P3 of
seeds/004_7707b4f7c75821ae.txt; `robctl.bounds.PassivityRegressor`, the
Christoffel C by polarisation) and ρ ≥ ‖θ − θ0‖ for every θ in the set.

The OCR of seed 002 lost the two cases of u_r and the names of the gains; the
law above is Spong's (1992) as the surviving text of §5 describes it: Q of
seed 002 is K here, η is σ, and (11)'s "−Qη" is the −Kσ term. robctl's θ is its own parameter vector
(10 Pinocchio dynamic parameters per body, then armature, viscous and
Coulomb friction per joint), not Spong's six-element θ(b) of seed 002 §6, so
ρ differs from the seed's ρ ≤ 13.46 (see experiments/README.md).

ρ is computed from the told set, never typed in: the maximum of ‖θ − θ0‖
over a zonotope is attained at one of its 2^k candidate vertices (a convex
function over a polytope), so for k ≤ `VERTEX_LIMIT` generators robctl takes
that exact maximum (``rho_method = "vertices"``); for more generators it
takes the sound bound ‖θc − θ0‖ + min(Σ‖g_i‖, ‖G‖₂·√k)
(``rho_method = "triangle"``).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from ..bounds import PassivityRegressor
from ..schema import PerJoint
from ..uncertainty import ParameterZonotope
from .base import (
    Controller,
    ControllerContext,
    ControllerParams,
    ControllerTags,
    LoggingTags,
    Measurement,
    ReferenceSample,
    positive_per_joint,
)
from .slotine_li import SlidingReference

VERTEX_LIMIT = 16
"""Largest number of generators for which ρ is the exact maximum over vertices."""


class SpongRobustParams(ControllerParams):
    """Gains of `SpongRobust` (seed 002 §5, eq. (11))."""

    kind: Literal["spong_robust"] = "spong_robust"
    Lambda: PerJoint = Field(1.0, description="Λ of v = q̇_d − Λq̃ (diagonal), 1/s")
    K: PerJoint = Field(20.0, description="K of the −Kσ term (Q of seed 002), N·m·s/rad")
    epsilon: float = Field(0.07, gt=0, description="boundary layer ε on ‖Yᵀσ‖ (seed 002 §6: 0.07)")
    rho_scale: float = Field(1.0, gt=0, description="multiplies the computed ρ (1: the bound itself)")


def parameter_deviation_bound(Z: ParameterZonotope, theta0: np.ndarray) -> tuple[float, str]:
    """ρ ≥ ‖θ − θ0‖ for every θ of the zonotope, and how it was obtained.

    Parameters
    ----------
    Z : ParameterZonotope
        The told parameter set, centre (p,), generators (p, k).
    theta0 : ndarray, shape (p,)
        The nominal parameter vector.

    Returns
    -------
    rho : float
        Exact maximum over the 2^k vertices when k ≤ `VERTEX_LIMIT`, else the
        sound bound ‖c − θ0‖ + min(Σ_i ‖g_i‖, ‖G‖₂ √k).
    method : {"vertices", "triangle"}
    """
    offset = Z.center - np.asarray(theta0, dtype=float)
    if Z.k == 0:
        return float(np.linalg.norm(offset)), "vertices"
    if Z.k <= VERTEX_LIMIT:
        vertices = Z.vertices() - np.asarray(theta0, dtype=float)
        return float(np.linalg.norm(vertices, axis=1).max()), "vertices"
    spread = min(
        float(np.linalg.norm(Z.generators, axis=0).sum()), float(np.linalg.norm(Z.generators, 2)) * np.sqrt(Z.k)
    )
    return float(np.linalg.norm(offset)) + spread, "triangle"


def spong_robust_term(w: np.ndarray, rho: float, epsilon: float, out: np.ndarray) -> np.ndarray:
    """u_r of seed 002 eq. (11) from w = Yᵀσ (p,), into ``out`` (p,).

    −ρ w/‖w‖ outside the boundary layer (‖w‖ > ε), −(ρ/ε) w inside.
    """
    norm = float(np.sqrt(w.dot(w)))
    scale = rho / norm if norm > epsilon else rho / epsilon
    np.multiply(w, -scale, out=out)
    return out


class SpongRobust(Controller):
    """u = Y(q, q̇, v, a)(θ0 + u_r) − Kσ, N·m (seed 002 §5, eq. (11); Spong 1992)."""

    Params = SpongRobustParams
    tags = ControllerTags(
        description="Spong (1992) regressor-based robust control, ρ from the set (seed 002 §5)",
        logging=LoggingTags(
            constant_units={"rho": "‖θ − θ0‖ (θ's mixed units)", "rho_method": "", "epsilon": "on ‖Yᵀσ‖ (mixed units)"}
        ),
    )

    def __init__(self, params: SpongRobustParams, ctx: ControllerContext) -> None:
        super().__init__(params, ctx)
        self.Lambda, self.K = positive_per_joint({"Lambda": params.Lambda, "K": params.K}, self.n)
        self.theta0 = ctx.nominal.theta.copy()
        rho, self.rho_method = parameter_deviation_bound(ctx.uncertainty.parameters, self.theta0)
        self.rho = params.rho_scale * rho
        self.regressor = PassivityRegressor(ctx.robot)
        self._theta = np.zeros(self.theta0.size)
        self._u_r = np.zeros(self.theta0.size)
        self._w = np.zeros(self.theta0.size)
        self._k_sigma = np.zeros(self.n)
        self.sigma = self.add_signal("sigma", (self.n,), unit="rad/s")
        self.sliding = SlidingReference(self.Lambda, self.sigma)  # v, a, σ of seed 002 eq. (5)
        self.yts_norm = self.add_signal("yts_norm", unit="‖Yᵀσ‖ (mixed units)")
        self.u_r_norm = self.add_signal("u_r_norm", unit="‖u_r‖ (θ's mixed units)")

    def compute(self, t: float, meas: Measurement, ref: ReferenceSample) -> None:
        sliding = self.sliding
        sliding.update(meas, ref)  # q̃ = q − q_d, v = q̇_d − Λq̃, a, σ = q̇ − v (eq. (5))
        Y = self.regressor(meas.q, meas.dq, sliding.v, sliding.a)
        w = np.dot(self.sigma, Y, out=self._w)  # Yᵀσ
        spong_robust_term(w, self.rho, self.params.epsilon, self._u_r)
        np.add(self.theta0, self._u_r, out=self._theta)
        np.dot(Y, self._theta, out=self.command)
        self.command -= np.multiply(self.K, self.sigma, out=self._k_sigma)
        self.yts_norm[...] = np.sqrt(w.dot(w))
        self.u_r_norm[...] = np.sqrt(self._u_r.dot(self._u_r))

    def constants(self) -> dict[str, object]:
        """ρ (in robctl's θ coordinates) and how it was computed."""
        return {"rho": self.rho, "rho_method": self.rho_method, "epsilon": self.params.epsilon}
