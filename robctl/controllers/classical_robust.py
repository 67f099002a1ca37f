"""Classical robust inverse-dynamics control (Spong–Vidyasagar Lyapunov redesign).

Source: seeds/001_061f90cfaac33ab3.txt §IV-A-1 (benchmark of §IV-B), after
its reference [9] (Spong, Hutchinson & Vidyasagar, *Robot Modeling and
Control*, robust inverse dynamics). With e = q_d − q, ξ = (eᵀ, ėᵀ)ᵀ (eq. (11)),
A, B of eq. (12) and P from AᵀP + PA = −Q (eq. (13)):

    u = M0(q)(q̈_d + K_D ė + K_P e + ν_cr) + n0(q, q̇),
    ν_cr = ρ_cr(ξ) z/‖z‖  if ‖z‖ ≥ δ,   ρ_cr(ξ) z/δ  if ‖z‖ < δ,    z = BᵀPξ,
    ρ_cr(ξ) = (α_cr Q_M + α_cr ‖(K_P, K_D)‖ ‖ξ‖ + B_M (η_cr + β_d)) / (1 − α_cr),

with the constants of the §IV-A-1 assumptions, computed offline by sampling
the told set over a state box (robctl.offline_bounds; seed 001 §IV-B used
10^5 samples): B_m ≤ ‖M^-1‖ ≤ B_M, ‖I − M^-1 M0‖ ≤ α_cr < 1,
‖n0 − n‖ ≤ η_cr, ‖q̈_d‖ ≤ Q_M, ‖d‖ ≤ β_d.

Choices where the seed is loose: ρ_cr is taken with equality; the printed
"+ β_d" is read as B_M β_d (ν_cr is an acceleration: the disturbance enters
the error dynamics as M^-1 d, as η_cr does); the sampled α_cr must be < 1
strictly (1/(1 − α_cr)), else the spec is refused. ``nominal_inertia:
scalar`` (the default) is footnote 5: M0 = 2/(B_M + B_m) I, which makes
α_cr = (B_M − B_m)/(B_M + B_m) < 1 for any set; n0 stays the nominal
model's Coriolis, gravity and friction. ``model`` uses M0 = M(q, θ0), whose
α_cr is often ≥ 1 (planar2 with a 0–5 kg payload: 4.9).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import pinocchio as pin
from pydantic import Field, field_validator

from ..errors import SpecError
from ..kernels.friction import InPlaceFriction
from ..kernels.lyapunov import lyapunov_matrix
from ..offline_bounds import StateBox, StateBoxSpec, build_state_box, classical_robust_constants
from ..schema import PerJoint, Seed
from .base import (
    Controller,
    ControllerContext,
    ControllerParams,
    ControllerTags,
    LoggingTags,
    Measurement,
    ReferenceSample,
    TheoryTags,
    positive_per_joint,
)
from .ia_id import lyapunov_weights


class ClassicalRobustParams(ControllerParams):
    """Gains of `ClassicalRobust` (defaults: seed 001 eq. (38), δ = 0.4)."""

    kind: Literal["classical_robust"] = "classical_robust"
    kp: PerJoint = Field(225.0, description="K_P (diagonal), 1/s²")
    kd: PerJoint = Field(19.5, description="K_D (diagonal), 1/s")
    q_weights: list[float] = Field(
        [10.0, 1.0], description="Q of eq. (13): [q_e, q_ė] = diag(q_e I, q_ė I), or 2n diagonal entries"
    )
    delta: float = Field(0.4, description="boundary layer δ on ‖z‖ = ‖BᵀPξ‖")
    nominal_inertia: Literal["scalar", "model"] = Field(
        "scalar", description="the scalar M0 = 2/(B_M + B_m) I of seed 001 footnote 5, or M0 = M(q, θ0)"
    )
    samples: int = Field(100_000, ge=1, description="(state, parameter) samples for the offline constants")
    seed: Seed = Field(0, description="seed of the offline sampling")
    state_box: StateBoxSpec = Field(StateBoxSpec(), description="where the constants are sampled")

    @field_validator("delta")
    @classmethod
    def _positive_layer(cls, value: float) -> float:
        if value <= 0:
            raise ValueError("the boundary layer must be positive")
        return value


def boundary_layer_term(z: np.ndarray, rho: float, delta: float, out: np.ndarray) -> np.ndarray:
    """ν_cr of seed 001 §IV-A-1 into ``out`` (n,): ρ z/‖z‖ for ‖z‖ ≥ δ, ρ z/δ inside."""
    norm = float(np.sqrt(z.dot(z)))
    np.multiply(z, rho / max(norm, delta), out=out)
    return out


class ClassicalRobust(Controller):
    """u = M0(q)(q̈_d + K_D ė + K_P e + ν_cr) + n0(q, q̇), N·m (seed 001 §IV-A-1)."""

    Params = ClassicalRobustParams
    tags = ControllerTags(
        description="classical robust inverse dynamics, Spong–Vidyasagar, sampled bounds (seed 001 §IV-A-1)",
        logging=LoggingTags(
            constant_units={
                "bound_method": "",
                "samples": "count",
                "B_m": "1/(kg*m^2)",
                "B_M": "1/(kg*m^2)",
                "alpha_cr": "",
                "eta_cr": "N*m",
                "Q_M": "rad/s^2",
                "beta_d": "N*m",
                "rho_cr_0": "rad/s^2",
                "rho_cr_per_xi": "rad/s^2 per ‖ξ‖",
                "M0_scalar": "kg*m^2",
                **StateBox.CONSTANT_UNITS,
            }
        ),
        theory=TheoryTags(state_box_covers_ddq=True),
    )  # Q_M bounds ‖q̈_d‖

    def __init__(self, params: ClassicalRobustParams, ctx: ControllerContext) -> None:
        super().__init__(params, ctx)
        n = self.n
        self.kp, self.kd = positive_per_joint({"kp": params.kp, "kd": params.kd}, n)
        P = lyapunov_matrix(self.kp, self.kd, lyapunov_weights(params.q_weights, n))
        self.P_e, self.P_de = P[n:, :n].copy(), P[n:, n:].copy()  # z = BᵀPξ = P_e e + P_de ė
        box = build_state_box(params.state_box, n, ctx.reference)
        self.box = box
        scalar = params.nominal_inertia == "scalar"
        self.bounds = classical_robust_constants(
            ctx.robot, ctx.uncertainty, box, ctx.nominal.theta, params.samples, params.seed, scalar
        )
        b = self.bounds
        if not b.alpha < 1.0:
            raise SpecError(
                f"the sampled set gives α_cr = max‖I − M⁻¹M0‖ = {b.alpha:.4g} ≥ 1; the design needs "
                "α_cr < 1 (try nominal_inertia: scalar, footnote 5, or a smaller set)",
                path="nominal_inertia",
            )
        gain_norm = float(np.sqrt(self.kp**2 + self.kd**2).max())  # ‖(K_P, K_D)‖ for diagonal gains
        scale = 1.0 / (1.0 - b.alpha)
        self.rho_0 = scale * (b.alpha * b.Q_M + b.B_M * (b.eta + b.beta_d))
        self.rho_xi = scale * b.alpha * gain_norm
        self._model = ctx.nominal.model
        self._data = self._model.createData()
        self._friction = InPlaceFriction(ctx.nominal)
        self._de = np.zeros(n)
        self._y = np.zeros(n)
        self._z = np.zeros(n)
        self._nu = np.zeros(n)
        self._tmp = np.zeros(n)
        self.e = self.add_signal("e", (n,), unit="rad")
        self.rho = self.add_signal("rho", unit="rad/s^2")
        self.z_norm = self.add_signal("z_norm", unit="‖B^T P ξ‖ (ξ mixes rad, rad/s)")

    def compute(self, t: float, meas: Measurement, ref: ReferenceSample) -> None:
        e, de, y, z = self.e, self._de, self._y, self._z
        np.subtract(ref.q, meas.q, out=e)
        np.subtract(ref.dq, meas.dq, out=de)
        np.dot(self.P_e, e, out=z)
        np.dot(self.P_de, de, out=self._tmp)
        z += self._tmp
        xi_norm = float(np.sqrt(e.dot(e) + de.dot(de)))
        rho = self.rho_0 + self.rho_xi * xi_norm
        boundary_layer_term(z, rho, self.params.delta, self._nu)
        np.multiply(self.kp, e, out=y)
        np.multiply(self.kd, de, out=self._tmp)
        y += self._tmp
        y += ref.ddq
        y += self._nu
        if self.bounds.scalar_inertia is None:
            self.command[:] = pin.rnea(self._model, self._data, meas.q, meas.dq, y)
        else:
            self.command[:] = pin.nonLinearEffects(self._model, self._data, meas.q, meas.dq)
            np.multiply(y, self.bounds.scalar_inertia, out=self._tmp)
            self.command += self._tmp
        self.command += self._friction(meas.dq)
        self.rho[...] = rho
        self.z_norm[...] = np.sqrt(z.dot(z))

    def state_box(self) -> StateBox:
        """The (q, q̇) box and Q_M the constants were sampled over (seed 001 §IV-A-1 assumptions)."""
        return self.box

    def constants(self) -> dict[str, object]:
        """B_m, B_M, α_cr, η_cr, Q_M, β_d, ρ_cr(0) and the sampled box (seed 001 §IV-A-1)."""
        b = self.bounds
        out: dict[str, object] = {
            "bound_method": "sampling",
            "samples": self.params.samples,
            "B_m": b.B_m,
            "B_M": b.B_M,
            "alpha_cr": b.alpha,
            "eta_cr": b.eta,
            "Q_M": b.Q_M,
            "beta_d": b.beta_d,
            "rho_cr_0": self.rho_0,
            "rho_cr_per_xi": self.rho_xi,
        }
        if b.scalar_inertia is not None:
            out["M0_scalar"] = b.scalar_inertia
        out.update(self.box.as_constants())
        return out
