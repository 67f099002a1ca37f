"""Adaptive sliding-mode control without a priori bounds (benchmark of seed 001).

Source: seeds/001_061f90cfaac33ab3.txt §IV-A-3, eq. (37), after its
reference [28] (Roy et al., adaptive sliding mode for Euler–Lagrange
systems). With e = q_d − q and ξ = (eᵀ, ėᵀ)ᵀ (eq. (11)):

    u = Λ r + ρ(t) sgn(r),   r = ė + Q e                                  (37)
    ρ(t) = K̂0 + K̂1 ‖ξ‖ + K̂2 ‖ξ‖²,   K̂_i(0) > 0,  α_i > 0

No model term is computed. ``adaptive: false`` (or t < ``adaptive_start``)
gives u_asm,1 = Λ r, the "without adaptive-robust term" case of seed 001
§IV-C, with K̂ frozen at K̂(0); seed 001 switches the full law on at the
second run of its trajectory (``adaptive_start: 20``). sgn is element-wise
as printed (rᵀ sgn(r) = ‖r‖₁ ≥ ‖r‖).

Adaptation law. Seed 001 prints  dK̂_i/dt = ‖r‖ ‖ξ‖^i − α_i ‖ξ‖. Its
leakage term does not scale with K̂_i: whenever ‖r‖ ‖ξ‖^i < α_i ‖ξ‖ —
in sliding mode, where r ≈ 0, always — K̂_i decreases without bound,
becomes negative, and ρ sgn(r) then pushes away from the sliding surface;
no Lyapunov argument gives boundedness (tests/controllers/test_benchmark_controllers.py
shows K̂_1, K̂_2 crossing zero within 2 s on a well-tracked two-link arm). Reference [28] is not among the
seeds; the adaptive-robust designs of its authors use the σ-modification
form, which is robctl's default (``adaptation_law: leakage``):

    dK̂_i/dt = ‖r‖ ‖ξ‖^i − α_i K̂_i,

which keeps K̂_i(t) ≥ K̂_i(0) e^(−α_i t) > 0 and, with
V = ½ rᵀMr + ½ Σ (K̂_i − K_i*)², gives the uniform ultimate boundedness
seed 001 claims. ``adaptation_law: printed`` integrates the printed law
as is. Both are integrated by explicit Euler over each sample (ZOH).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import Field

from ..errors import SpecError
from ..schema import PerJoint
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

N_GAINS = 3  # K̂0, K̂1, K̂2


class AdaptiveSlidingModeParams(ControllerParams):
    """Gains of `AdaptiveSlidingMode` (defaults: seed 001 §IV-C, scalar form)."""

    kind: Literal["adaptive_sliding_mode"] = "adaptive_sliding_mode"
    Lambda: PerJoint = Field(25.0, description="Λ_asm (diagonal), N·m·s/rad")
    Q: PerJoint = Field(25.0, description="Q_asm of r = ė + Q e (diagonal), 1/s")
    alpha: float | list[float] = Field([0.07, 0.3, 0.3], description="α_0, α_1, α_2 of the adaptation law")
    k_hat0: float | list[float] = Field(0.1, description="K̂_0(0), K̂_1(0), K̂_2(0) > 0 (one value or three)")
    adaptive: bool = Field(True, description="false: u_asm,1 = Λ r only")
    adaptive_start: float = Field(0.0, ge=0, description="time from which the adaptive term acts, s")
    adaptation_law: Literal["leakage", "printed"] = Field(
        "leakage", description="leakage: dK̂_i = ‖r‖‖ξ‖^i − α_i K̂_i; printed: − α_i ‖ξ‖ (seed 001 as printed)"
    )


def _three_positive(value: float | list[float], name: str) -> np.ndarray:
    """One value or three (for K̂0, K̂1, K̂2) as a positive (3,) array; SpecError otherwise."""
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.size == 1:
        arr = np.full(N_GAINS, float(arr[0]))
    if arr.shape != (N_GAINS,):
        raise SpecError(f"expected one value or {N_GAINS} (for K̂0, K̂1, K̂2), got {arr.size}", path=name)
    if np.any(arr <= 0):
        raise SpecError("must be positive", path=name)
    return arr


def switching_gain(k_hat: np.ndarray, xi_norm: float) -> float:
    """ρ = K̂0 + K̂1‖ξ‖ + K̂2‖ξ‖² (seed 001 §IV-A-3)."""
    return float(k_hat[0] + xi_norm * (k_hat[1] + xi_norm * k_hat[2]))


def adaptation_rate(
    k_hat: np.ndarray, r_norm: float, xi_norm: float, alpha: np.ndarray, law: str, out: np.ndarray
) -> np.ndarray:
    """dK̂/dt (3,) into ``out``: ‖r‖‖ξ‖^i minus α_i K̂_i (leakage) or α_i‖ξ‖ (printed, seed 001)."""
    out[0], out[1], out[2] = r_norm, r_norm * xi_norm, r_norm * xi_norm * xi_norm
    out -= alpha * (k_hat if law == "leakage" else xi_norm)
    return out


@dataclass(slots=True)
class AdaptiveSlidingModeState:
    """Per-run state of `AdaptiveSlidingMode`: the estimates K̂ (3,) (K̂0, K̂1, K̂2), updated in place."""

    k_hat: np.ndarray


class AdaptiveSlidingMode(Controller):
    """u = Λ r + ρ(t) sgn(r), N·m, ρ from adaptive K̂ (seed 001 eq. (37))."""

    Params = AdaptiveSlidingModeParams
    tags = ControllerTags(
        description="adaptive sliding mode, no model, no a priori bounds (seed 001 §IV-A-3, eq. (37))",
        logging=LoggingTags(
            constant_units={
                "Lambda": "N*m*s/rad",
                "Q": "1/s",
                "alpha_adapt": "adaptation rates of K̂_0…K̂_2",
                "k_hat0": "K̂_0(0), K̂_1(0), K̂_2(0) (N·m, N·m/‖ξ‖, N·m/‖ξ‖²)",
                "adaptation_law": "",
            }
        ),
    )

    def __init__(self, params: AdaptiveSlidingModeParams, ctx: ControllerContext) -> None:
        super().__init__(params, ctx)
        n = self.n
        self.Lambda, self.Q = positive_per_joint({"Lambda": params.Lambda, "Q": params.Q}, n)
        self.alpha = _three_positive(params.alpha, "alpha")
        self.k_hat0 = _three_positive(params.k_hat0, "k_hat0")
        self._de = np.zeros(n)
        self._r = np.zeros(n)
        self._sgn = np.zeros(n)
        self._rate, self._step = np.zeros(N_GAINS), np.zeros(N_GAINS)
        self.e = self.add_signal("e", (n,), unit="rad")
        self.r_norm = self.add_signal("r_norm", unit="rad/s")
        self.k_hat = self.add_signal("k_hat", (N_GAINS,), unit="N*m, N*m per ‖ξ‖, N*m per ‖ξ‖² (K̂0, K̂1, K̂2)")
        self.rho = self.add_signal("rho", unit="N*m")

    def initial_state(self) -> AdaptiveSlidingModeState:
        """K̂ = K̂(0)."""
        return AdaptiveSlidingModeState(k_hat=self.k_hat0.copy())

    def compute(self, t: float, meas: Measurement, ref: ReferenceSample) -> None:
        e, de, r = self.e, self._de, self._r
        np.subtract(ref.q, meas.q, out=e)
        np.subtract(ref.dq, meas.dq, out=de)
        np.multiply(self.Q, e, out=r)
        r += de
        np.multiply(self.Lambda, r, out=self.command)
        k_hat = self.state.k_hat
        self.k_hat[:] = k_hat
        r_norm = float(np.sqrt(r.dot(r)))
        self.r_norm[...] = r_norm
        if not (self.params.adaptive and t >= self.params.adaptive_start):
            self.rho[...] = 0.0
            return
        xi_norm = float(np.sqrt(e.dot(e) + de.dot(de)))
        rho = switching_gain(k_hat, xi_norm)
        np.sign(r, out=self._sgn)
        self._sgn *= rho
        self.command += self._sgn
        self.rho[...] = rho
        adaptation_rate(k_hat, r_norm, xi_norm, self.alpha, self.params.adaptation_law, self._rate)
        k_hat += np.multiply(self._rate, self.ctx.dt, out=self._step)

    def constants(self) -> dict[str, object]:
        """The design: Λ, Q, α, K̂(0), adaptation law."""
        return {
            "Lambda": self.Lambda.tolist(),
            "Q": self.Q.tolist(),
            "alpha_adapt": self.alpha.tolist(),
            "k_hat0": self.k_hat0.tolist(),
            "adaptation_law": self.params.adaptation_law,
        }
