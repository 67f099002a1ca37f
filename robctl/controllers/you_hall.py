"""Model-based feedforward + PD + VS-type robust postcompensation, known or adaptive bounds.

Source: seeds/000_3b4f5ed51169e167.txt (You & Hall). Errors (§2):
e_p = q − q_d, ė_r = q̇_d − F e_p, e_s = q̇ − ė_r = ė_p + F e_p, F = εI,
z̄ = [e_pᵀ, ė_pᵀ]ᵀ. The law is T = T̄_m + T̂_n (2):

    T̄_m = M0(q_d) ë_r + C0(q_d, q̇_d) ė_r + G0(q_d) − K e_s             (2)
    T̂_n = −Φ̂² e_s / (‖e_s‖ Φ̂ + η),   η = σ e^(−κt)                      (6)
    Φ̂   = U_s ĉ,  U_s = [1, ‖z̄‖, …, ‖z̄‖^m]                 (Lemma 2, §3)
    ĉ̇   = P_s (U_sᵀ ‖e_s‖ − ω_s ĉ)          (5, adaptive: σ-modification)

with ë_r = q̈_d − F ė_p; C0 is the Christoffel form
(`robctl.bounds.passivity_torque`). ``adaptive: false`` is the non-adaptive
controller of the authors' paper (I) the seed cites: Φ = U_s c with known
coefficients ``c``. The adaptation (5) is integrated by explicit Euler at the sampling
time; the command of sample k uses ĉ_k. robctl adds the nominal friction at
the desired velocity, f0(q̇_d), to T̄_m (zero for a frictionless nominal
model). 0/0 in (6) (Φ̂ = 0 and η = 0) is taken as 0. The OCR of §4 prints
the adaptation gain as "U_u = diag(15, 5, 5)": robctl reads it as P_s of (5),
the only (m+1)×(m+1) gain of the law.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from pydantic import Field, ValidationInfo, field_validator

from ..bounds import passivity_torque
from ..errors import SpecError
from ..kernels.friction import InPlaceFriction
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
from .slotine_li import SlidingReference

_ADAPTIVE_ONLY = ("P_s", "omega_s", "c_hat0")


class YouHallParams(ControllerParams):
    """Gains of `YouHall`; defaults are the seed's §4 values (K = 200, ε = 2, σ = 0.1, κ = 0,
    P_s = diag(15, 5, 5), ω_s = 0.1, ĉ(0) = 0)."""

    kind: Literal["you_hall"] = "you_hall"
    K: PerJoint = Field(200.0, description="feedback gain K of −K e_s (2), N·m·s/rad")
    epsilon: PerJoint = Field(2.0, description="F = εI of the sliding variable e_s, 1/s")
    sigma: float = Field(0.1, ge=0, description="η(0) of η = σ e^(−κt) (6), N·m")
    kappa: float = Field(0.0, ge=0, description="decay rate κ of η (6), 1/s")
    adaptive: bool = Field(True, description="adapt the bound coefficients by (5); else use `c`")
    c: list[float] | None = Field(None, description="known bound coefficients c0…c_m (non-adaptive), N·m/rad^i")
    P_s: list[float] = Field([15.0, 5.0, 5.0], min_length=1, description="adaptation gains (diagonal)")
    omega_s: float = Field(0.1, ge=0, description="σ-modification leakage ω_s of (5)")
    c_hat0: list[float] | None = Field(None, description="ĉ(0) (default zeros)")

    @field_validator("c")
    @classmethod
    def _known_bounds(cls, value: list[float] | None, info: ValidationInfo) -> list[float] | None:
        if value is not None and info.data.get("adaptive"):
            raise ValueError(
                "known bound coefficients are only used with adaptive: false (the adaptive law starts from c_hat0)"
            )
        if value is not None and any(v < 0 for v in value):
            raise ValueError("bound coefficients must be non-negative")
        return value

    @field_validator(*_ADAPTIVE_ONLY)
    @classmethod
    def _adaptive_only(cls, value: Any, info: ValidationInfo) -> Any:
        if info.data.get("adaptive") is False:
            raise ValueError(f"{info.field_name} is only used with adaptive: true")
        return value

    @field_validator("P_s")
    @classmethod
    def _positive_gains(cls, value: list[float]) -> list[float]:
        if any(v <= 0 for v in value):
            raise ValueError("adaptation gains must be positive")
        return value


def postcompensation(e_s: np.ndarray, phi: float, eta: float, out: np.ndarray) -> np.ndarray:
    """T̂_n = −Φ² e_s/(‖e_s‖Φ + η) (seed 000 eq. (6)) into ``out`` (n,), N·m."""
    denominator = float(np.sqrt(e_s.dot(e_s))) * phi + eta
    if denominator <= 0.0:
        out[:] = 0.0
    else:
        np.multiply(e_s, -phi * phi / denominator, out=out)
    return out


def bound_regressor(z_norm: float, out: np.ndarray) -> np.ndarray:
    """U_s = [1, ‖z̄‖, …, ‖z̄‖^m] (m+1,) into ``out`` (seed 000 §3)."""
    out[0] = 1.0
    for i in range(1, out.size):
        out[i] = out[i - 1] * z_norm
    return out


@dataclass(slots=True)
class YouHallState:
    """Per-run state of `YouHall`: the bound coefficients ĉ (m+1,), updated in place by (5)."""

    c: np.ndarray


class YouHall(Controller):
    """Feedforward on q_d + PD on e_s + robust term with known or adaptive bounds, N·m (seed 000)."""

    Params = YouHallParams
    tags = ControllerTags(
        description="You & Hall feedforward + PD + VS postcompensation, known or adaptive bounds (seed 000)"
    )

    def __init__(self, params: YouHallParams, ctx: ControllerContext) -> None:
        super().__init__(params, ctx)
        n = self.n
        self.K, self.F = positive_per_joint({"K": params.K, "epsilon": params.epsilon}, n)
        if params.adaptive:
            self.P_s = np.asarray(params.P_s, dtype=float)
            m1 = self.P_s.size
            self.c0 = np.zeros(m1) if params.c_hat0 is None else np.asarray(params.c_hat0, dtype=float)
            if self.c0.shape != (m1,):
                raise SpecError(f"ĉ(0) needs {m1} values (one per entry of P_s)", path="c_hat0")
        else:
            if params.c is None:
                raise SpecError("the non-adaptive controller needs the bound coefficients `c`", path="c")
            self.c0 = np.asarray(params.c, dtype=float)
            self.P_s = np.zeros(self.c0.size)
        nominal = ctx.nominal
        self._model, self._data = nominal.model, nominal.model.createData()
        self._friction = InPlaceFriction(nominal)
        self._work = np.zeros((n, 4))
        self._tn, self._k_es = np.zeros(n), np.zeros(n)
        self._U = np.zeros(self.c0.size)
        self._rate, self._leak = np.zeros(self.c0.size), np.zeros(self.c0.size)
        self._dt_P_s = ctx.dt * self.P_s  # Δt P_s of the Euler step of (5)
        self.e_s = self.add_signal("e_s", (n,), unit="rad/s")
        self.sliding = SlidingReference(self.F, self.e_s)  # e_p, ė_p, ė_r, ë_r, e_s of §2 (Λ = F)
        self.c_hat = self.add_signal("c_hat", (self.c0.size,), unit="N*m per ‖z̄‖^i, i = 0…m (φ = U_sᵀĉ)")
        self.phi_hat = self.add_signal("phi_hat", unit="N*m")

    def initial_state(self) -> YouHallState:
        """ĉ = ĉ(0) (adaptive) or c (known)."""
        return YouHallState(c=self.c0.copy())

    def compute(self, t: float, meas: Measurement, ref: ReferenceSample) -> None:
        p, sliding = self.params, self.sliding
        sliding.update(meas, ref)  # e_p = q − q_d, ė_r = q̇_d − F e_p, ë_r, e_s = q̇ − ė_r
        e, de = sliding.e, sliding.de
        passivity_torque(self._model, self._data, ref.q, ref.dq, sliding.v, sliding.a, self.command, self._work)
        if self._friction.active:
            self.command += self._friction(ref.dq)
        self.command -= np.multiply(self.K, self.e_s, out=self._k_es)  # T̄_m (2)
        c = self.state.c
        U = bound_regressor(float(np.sqrt(e.dot(e) + de.dot(de))), self._U)
        phi = float(U.dot(c))
        eta = p.sigma * np.exp(-p.kappa * t)
        self.command += postcompensation(self.e_s, phi, eta, self._tn)  # T̂_n (6)
        self.c_hat[:] = c
        self.phi_hat[...] = phi
        if p.adaptive:  # ĉ̇ = P_s(U_sᵀ‖e_s‖ − ω_s ĉ) (5)
            s_norm = float(np.sqrt(self.e_s.dot(self.e_s)))
            rate = np.multiply(U, s_norm, out=self._rate)
            rate -= np.multiply(c, p.omega_s, out=self._leak)
            rate *= self._dt_P_s
            c += rate
