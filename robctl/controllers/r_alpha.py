"""The r-α robust tracker of Zenieh & Corless.

Sources: seeds/002_116e717fbd0db67c.txt §3 (controller (8), conditions (7),
(9), Assumption; β2 by §4) and seeds/001_061f90cfaac33ab3.txt §IV-A-2, which
restates it legibly (the OCR of seed 002 lost the equations). With
e = q_d − q (seed 001 sign; seed 002 uses q̃ = q − q_d = −e):

    r = ė + Λ e,   q̇_a = q̇_d + Λ e,   q̈_a = q̈_d + Λ ė          (seed 001 (20), (22))
    ρ = β1 ‖q̈_a‖ + β2 ‖q̇_a‖ ‖q̇‖ + β3
    u = Q r + ρ² r / (ρ ‖r‖ + δ)                                (seed 002 (8))

with λ_min(M) ≥ β0, λ_max(M) ≤ β1, ‖C(q, q̇)‖ ≤ β2 ‖q̇‖, ‖g + f − d‖ ≤ β3
over the set and the state box (computed offline by sampling,
robctl.offline_bounds; seed 001 §IV-C used 10^5 samples), and the design
conditions of seed 001 §IV-A-2 / seed 002 (7), (9):

    λ_min(Λ) ≥ α,   λ_min(Q) ≥ α β1,   0 < δ ≤ (α r)² λ_min(Q) β0 / β1.

Then every solution satisfies ‖e(t)‖ ≤ c e^(−αt) + r (seed 002 §2
definition): with V = ½ rᵀ M r, V̇ ≤ −λ_min(Q)‖r‖² + δ ≤ −2α V + δ, so ‖r‖
converges at rate α to ≤ sqrt(δ β1 / (λ_min(Q) β0)) ≤ α r, and ė = −Λ e + r
takes e to the ball of radius r. Defaults are the smallest admissible
gains: Λ = α I, Q = α β1 I (seed 001 §IV-C), δ at its upper limit. No model
is evaluated online.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, ValidationInfo, field_validator

from ..errors import SpecError
from ..offline_bounds import RAlphaBounds, StateBox, StateBoxSpec, build_state_box, r_alpha_bounds
from ..schema import PerJoint, Seed
from .base import (
    Controller,
    ControllerContext,
    ControllerParams,
    ControllerTags,
    LoggingTags,
    Measurement,
    ReferenceSample,
    per_joint,
)


class RAlphaParams(ControllerParams):
    """Design parameters of `RAlpha` (defaults: seed 002 §6, α = 1, r = 0.3)."""

    kind: Literal["r_alpha"] = "r_alpha"
    alpha: float = Field(1.0, description="prescribed convergence rate α, 1/s")
    r: float = Field(0.3, description="prescribed tolerance r on ‖e‖, rad")
    Lambda: PerJoint | None = Field(None, description="Λ (diagonal), 1/s; default α; must be ≥ α")
    Q: PerJoint | None = Field(None, description="Q (diagonal), N·m·s/rad; default α β1; must be ≥ α β1")
    delta: float | None = Field(
        None, description="δ, N·m·rad/s (units of ρ‖r‖); default and maximum (α r)² λ_min(Q) β0/β1"
    )
    samples: int = Field(100_000, ge=1, description="(state, parameter) samples for β0…β3")
    seed: Seed = Field(0, description="seed of the offline sampling")
    state_box: StateBoxSpec = Field(StateBoxSpec(), description="where β0…β3 are sampled")

    @field_validator("alpha", "r")
    @classmethod
    def _positive(cls, value: float, info: ValidationInfo) -> float:
        if value <= 0:
            what = "convergence rate" if info.field_name == "alpha" else "tolerance"
            raise ValueError(f"the {what} must be positive")
        return value


def r_alpha_delta_max(alpha: float, r: float, q_min: float, bounds: RAlphaBounds) -> float:
    """Largest admissible δ = (α r)² λ_min(Q) β0/β1 (seed 001 §IV-A-2; seed 002 (9)), N·m·rad/s."""
    return (alpha * r) ** 2 * q_min * bounds.beta0 / bounds.beta1


def r_alpha_rho(beta: RAlphaBounds, ddq_a: np.ndarray, dq_a: np.ndarray, dq: np.ndarray) -> float:
    """ρ = β1‖q̈_a‖ + β2‖q̇_a‖‖q̇‖ + β3, N·m (seed 001 §IV-A-2)."""
    return (
        beta.beta1 * float(np.sqrt(ddq_a.dot(ddq_a)))
        + beta.beta2 * float(np.sqrt(dq_a.dot(dq_a) * dq.dot(dq)))
        + beta.beta3
    )


class RAlpha(Controller):
    """u = Q r + ρ² r/(ρ‖r‖ + δ), N·m (seed 002 (8); seed 001 §IV-A-2)."""

    Params = RAlphaParams
    tags = ControllerTags(
        description="Zenieh–Corless r-α robust tracker, sampled β0…β3 (seed 002 §3, seed 001 §IV-A-2)",
        logging=LoggingTags(
            constant_units={
                "bound_method": "",
                "samples": "count",
                "beta0": "kg*m^2",
                "beta1": "kg*m^2",
                "beta2": "kg*m^2",
                "beta3": "N*m",
                "alpha": "1/s",
                "r": "rad",
                "Lambda": "1/s",
                "Q": "N*m*s/rad",
                "delta": "N*m*rad/s",
                "delta_max": "N*m*rad/s",
                **StateBox.CONSTANT_UNITS,
            }
        ),
    )

    def __init__(self, params: RAlphaParams, ctx: ControllerContext) -> None:
        super().__init__(params, ctx)
        n = self.n
        self.box = build_state_box(params.state_box, n, ctx.reference)
        self.beta = r_alpha_bounds(ctx.robot, ctx.uncertainty, self.box, params.samples, params.seed)
        if not self.beta.beta0 > 0:
            raise SpecError("the sampled λ_min(M) is not positive: the set admits a singular inertia", path="samples")
        self.Lambda = self._gain(params.Lambda, params.alpha, params.alpha, "Lambda", "α")
        alpha_beta1 = params.alpha * self.beta.beta1
        self.Q = self._gain(params.Q, alpha_beta1, alpha_beta1, "Q", "α β1")
        self.delta_max = r_alpha_delta_max(params.alpha, params.r, float(self.Q.min()), self.beta)
        self.delta = self.delta_max if params.delta is None else params.delta
        if not 0 < self.delta <= self.delta_max:
            raise SpecError(f"must satisfy 0 < δ ≤ (α r)² λ_min(Q) β0/β1 = {self.delta_max:.4g}", path="delta")
        self._de = np.zeros(n)
        self._r = np.zeros(n)
        self._dq_a = np.zeros(n)
        self._ddq_a = np.zeros(n)
        self.e = self.add_signal("e", (n,), unit="rad")
        self.r_norm = self.add_signal("r_norm", unit="rad/s")
        self.rho = self.add_signal("rho", unit="N*m")

    def _gain(self, value: PerJoint | None, default: float, minimum: float, name: str, what: str) -> np.ndarray:
        gain = np.full(self.n, default) if value is None else per_joint(value, self.n, name)
        if np.any(gain < minimum * (1 - 1e-12)):
            raise SpecError(f"must be ≥ {what} = {minimum:.4g} on every joint (seed 001 §IV-A-2)", path=name)
        return gain

    def compute(self, t: float, meas: Measurement, ref: ReferenceSample) -> None:
        e, de, r = self.e, self._de, self._r
        np.subtract(ref.q, meas.q, out=e)
        np.subtract(ref.dq, meas.dq, out=de)
        np.multiply(self.Lambda, e, out=self._dq_a)
        np.add(de, self._dq_a, out=r)  # r = ė + Λe
        self._dq_a += ref.dq  # q̇_a = q̇_d + Λe
        np.multiply(self.Lambda, de, out=self._ddq_a)
        self._ddq_a += ref.ddq  # q̈_a = q̈_d + Λė
        rho = r_alpha_rho(self.beta, self._ddq_a, self._dq_a, meas.dq)
        r_norm = float(np.sqrt(r.dot(r)))
        np.multiply(self.Q, r, out=self.command)
        np.multiply(r, rho * rho / (rho * r_norm + self.delta), out=self._ddq_a)  # reuse the buffer
        self.command += self._ddq_a
        self.r_norm[...] = r_norm
        self.rho[...] = rho

    def state_box(self) -> StateBox:
        """The (q, q̇) box β0…β3 were sampled over (they do not involve q̈_d)."""
        return self.box

    def constants(self) -> dict[str, object]:
        """β0…β3, the design (Λ, Q, δ) and the sampled box."""
        b, p = self.beta, self.params
        out: dict[str, object] = {
            "bound_method": "sampling",
            "samples": p.samples,
            "beta0": b.beta0,
            "beta1": b.beta1,
            "beta2": b.beta2,
            "beta3": b.beta3,
            "alpha": p.alpha,
            "r": p.r,
            "Lambda": self.Lambda.tolist(),
            "Q": self.Q.tolist(),
            "delta": self.delta,
            "delta_max": self.delta_max,
        }
        out.update(self.box.as_constants())
        return out
