"""Interval-arithmetic passivity-based (IA-PB) robust control: GUUB and robust performance.

Source: seed 001_061f90cfaac33ab3.txt (Giusti, Liu, Althoff), §III-B:
u = M0(q) q̈_a + C0(q, q̇) q̇_a + f0(q̇) + g0(q) − v_PB (eq. (19)),
q̇_a = q̇_d + Kr e (eq. (20)), r = ė + Kr e (eq. (22)), ρ of eq. (25) over
[Φ_PB] = w_PB(q, q̇, q̇_a, q̈_a, Δ0, [Δ], [d]) (eq. (23), (24)) by
robctl/bounds.py, and
- GUUB: v_PB = −(κP ‖ρ‖ + φP) r (eq. (29)); ultimately
  ‖r‖ ≤ (1/κP) sqrt(λM/λm);
- robust performance: v_PB = −(κ(t) ‖ρ‖ + φ(t)) r (eq. (30)) with
  φ(t) = φP + φI ∫ f(‖e‖) dτ, κ(t) = κP + κI ∫ f(‖e‖) dτ, f = 0 inside the
  ε-ball and ‖e‖ (or the constant α of footnote 4) outside. The integral runs
  only on [integral_start, integral_stop) (the practical advice of §IV-D).

q̈_a = q̈_d + Kr ė, the derivative of eq. (20) (the OCR drops it; it is the
only choice for which eq. (21) follows from (19)).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from pydantic import Field, ValidationInfo, field_validator

from ..bounds import BoundSettings, inertia_eigen_range, passivity_torque, perturbation_bound
from ..kernels.compiled import compile_kernel
from ..kernels.friction import InPlaceFriction
from ..kernels.tracking_errors import REFERENCE_SIGNATURE, ROBUST_COMMAND_SIGNATURE, passivity_reference, robust_command
from ..schema import PerJoint
from .base import (
    BoundingController,
    Controller,
    ControllerContext,
    ControllerParams,
    ControllerTags,
    LoggingTags,
    Measurement,
    ReferenceSample,
    TheoryTags,
    per_joint,
)

_ROBUST_PERFORMANCE_ONLY = ("kappa_i", "phi_i", "epsilon", "f", "f_constant", "integral_start", "integral_stop")


class IaPbParams(ControllerParams, BoundSettings):
    """Parameters of `IaPassivityBased`; defaults are seed 001's §IV-C values."""

    kind: Literal["ia_pb"] = "ia_pb"
    variant: Literal["guub", "robust_performance"] = Field(
        "robust_performance", description="guub: eq. (29); robust_performance: eq. (30)"
    )
    k_r: PerJoint = Field(15.0, description="Kr (diagonal), 1/s")
    kappa_p: float = Field(1.0, gt=0, description="κP, s/rad per N·m of ‖ρ‖ (the paper takes ≥ 1)")
    phi_p: float = Field(1.0, gt=0, description="φP, N·m·s/rad (the paper takes ≥ 1)")
    kappa_i: float = Field(2.0, gt=0, description="κI, growth of κ(t) per rad·s of ∫f")
    phi_i: float = Field(500.0, gt=0, description="φI, growth of φ(t) per rad·s of ∫f")
    epsilon: float = Field(0.015, gt=0, description="required tracking precision ε, rad")
    f: Literal["norm", "constant"] = Field("norm", description="f(‖e‖) outside the ε-ball: ‖e‖ or α")
    f_constant: float | None = Field(None, gt=0, description="α of footnote 4, rad (default ε)")
    integral_start: float = Field(0.0, ge=0, description="integrals of κ(t), φ(t) start here, s")
    integral_stop: float | None = Field(None, gt=0, description="and stop here, s (default never)")

    @field_validator("k_r")
    @classmethod
    def _positive_definite(cls, value: PerJoint) -> PerJoint:
        if any(v <= 0 for v in (value if isinstance(value, list) else [value])):
            raise ValueError("Kr must be positive definite: every k_r > 0")
        return value

    @field_validator(*_ROBUST_PERFORMANCE_ONLY)
    @classmethod
    def _robust_performance_only(cls, value: Any, info: ValidationInfo) -> Any:
        if info.data.get("variant") == "guub":
            raise ValueError(f"{info.field_name} is only used by variant: robust_performance")
        return value

    @field_validator("integral_stop")
    @classmethod
    def _stop_after_start(cls, value: float | None, info: ValidationInfo) -> float | None:
        start = info.data.get("integral_start")
        if value is not None and start is not None and value <= start:
            raise ValueError("integral_stop must come after integral_start")
        return value


@dataclass(slots=True)
class IaPbState:
    """Per-run state of `IaPassivityBased`: ∫ f(‖e‖) dτ of eq. (30), rad·s (0 at the start)."""

    integral: float = 0.0


class IaPassivityBased(Controller, BoundingController):
    """IA-PB: u = M0 q̈_a + C0 q̇_a + f0 + g0 + (κ ‖ρ‖ + φ) r, N·m (seed 001 eq. (19), (29), (30)).

    The perturbation is bounded at (q, q̇, q̇_a, q̈_a), which is also
    `perturbation_point`; the nominal passivity torque is Y θ0 with the
    bound's regressor at that point, or, for ``interval_rnea``, Pinocchio
    RNEA by polarisation (`robctl.bounds.passivity_torque`). κ(t), φ(t) use
    the rectangle rule: the integral of f up to the previous sample.
    ``tags.theory.ultimate_bound`` = (1/κP) sqrt(λM/λm) (§III-B-1; also valid for the
    robust-performance variant since κ(t) ≥ κP and ρ includes the told
    disturbance box) with λm, λM of M(q, θ) estimated over the told set (the
    plant's, by assumption; ``inflate`` only enlarges the bound) by
    `robctl.bounds.inertia_eigen_range`, NaN if that set holds a non-positive
    inertia; the summary shows it next to the observed max ‖r‖ after
    ``simulation.settle_time``.
    """

    Params = IaPbParams
    tags = ControllerTags(
        description="interval-arithmetic passivity-based, GUUB / robust performance "
        "(Giusti et al., seed 001 (19), (29), (30))",
        logging=LoggingTags(constant_units={"lambda_m": "kg*m^2", "lambda_M": "kg*m^2", "inflate": ""}),
        theory=TheoryTags(ultimate_signal="r_norm"),
    )

    def __init__(self, params: IaPbParams, ctx: ControllerContext) -> None:
        super().__init__(params, ctx)
        n = self.n
        self.k_r = per_joint(params.k_r, n, "k_r")
        self.robust = params.variant == "robust_performance"
        self.alpha = params.f_constant if params.f_constant is not None else params.epsilon
        self.t_stop = np.inf if params.integral_stop is None else params.integral_stop
        nominal = ctx.nominal
        self._model, self._data, self._friction = nominal.model, nominal.model.createData(), InPlaceFriction(nominal)
        self.bound = perturbation_bound(ctx.robot, ctx.uncertainty, nominal.theta, params)
        self.lambda_m, self.lambda_M = inertia_eigen_range(ctx.robot, ctx.uncertainty)
        self.tags = self.tags.replace(
            theory={
                "ultimate_bound": (
                    float(np.sqrt(self.lambda_M / self.lambda_m) / params.kappa_p)
                    if self.lambda_m > 0
                    else float("nan")
                )
            }
        )
        self._rows = np.zeros((5, n))  # e, ė, r, q̇_a, q̈_a (robctl.kernels.tracking_errors)
        self.e, self.de, self.r, self.dq_a, self.ddq_a = self._rows
        self._reference = compile_kernel(passivity_reference, REFERENCE_SIGNATURE)
        self._command = compile_kernel(robust_command, ROBUST_COMMAND_SIGNATURE)
        self.add_signal("e", unit="rad", buffer=self.e)
        self.add_bound(self.bound.lower, self.bound.upper, params.bounds)  # the bound's own buffers, no copy
        self.rho_norm = self.add_signal("rho_norm", unit="N*m")
        self.r_norm = self.add_signal("r_norm", unit="rad/s")
        self.kappa = self.add_signal("kappa", unit="s/rad per N*m")
        self.phi = self.add_signal("phi", unit="N*m*s/rad")
        self._q, self._dq, self._work = np.zeros(n), np.zeros(n), np.zeros((n, 4))  # views of the last meas
        self._passivity = np.zeros(n)
        self._gains = (params.kappa_p, params.kappa_i, params.phi_p, params.phi_i)
        self._window = (params.integral_start, self.t_stop)  # [start, stop) of the integrals, s
        self._f_settings = (params.epsilon, params.f == "norm", self.alpha, ctx.dt)  # ε, f, α, dt of eq. (30)

    def initial_state(self) -> IaPbState:
        """The integral of f(‖e‖) at zero (κ = κP, φ = φP)."""
        return IaPbState(integral=0.0)

    def compute(self, t: float, meas: Measurement, ref: ReferenceSample) -> None:
        self._q, self._dq = q, dq = meas.q, meas.dq  # no copy: read within this sample (perturbation_point)
        e_norm, r_norm = self._reference(q, dq, ref.q, ref.dq, ref.ddq, self.k_r, self._rows)  # eq. (20), (22)
        bound = self.bound
        rho_norm = bound.passivity(q, dq, self.dq_a, self.ddq_a)
        kappa_p, kappa_i, phi_p, phi_i = self._gains
        if self.robust:
            integral = self.state.integral
            kappa, phi = kappa_p + kappa_i * integral, phi_p + phi_i * integral
        else:
            kappa, phi = kappa_p, phi_p
        nominal = bound.nominal if bound.uses_regressor else self._rnea_nominal()
        self._command(nominal, self.r, kappa * rho_norm + phi, self.command)  # nominal − v_PB, eq. (29) / (30)
        self.rho_norm[()], self.kappa[()], self.phi[()] = rho_norm, kappa, phi  # [()]: the fastest 0-d write
        self.r_norm[()] = r_norm
        if self.robust and self._window[0] <= t < self._window[1]:
            self._integrate(integral, e_norm)

    def _integrate(self, integral: float, e_norm: float) -> None:
        """∫ f(‖e‖) dτ by the rectangle rule: f = 0 inside the ε-ball, ‖e‖ or α outside (eq. (30))."""
        epsilon, use_norm, alpha, dt = self._f_settings
        if e_norm >= epsilon:
            self.state.integral = integral + (e_norm if use_norm else alpha) * dt

    def _rnea_nominal(self) -> np.ndarray:
        """M0 q̈_a + C0 q̇_a + f0 + g0 (n,) N·m by RNEA and polarisation (when the bound built no Y)."""
        torque = passivity_torque(
            self._model, self._data, self._q, self._dq, self.dq_a, self.ddq_a, self._passivity, self._work
        )
        torque += self._friction(self._dq)
        return torque

    def perturbation_point(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(q, q̇, q̇_a, q̈_a) of the last step: w_PB of eq. (23); q, q̇ are the measurement's buffers."""
        return self._q, self._dq, self.dq_a, self.ddq_a

    def constants(self) -> dict[str, Any]:
        """λm, λM (estimated over the told set, kg·m²) behind the ultimate bound, and β."""
        return {"lambda_m": self.lambda_m, "lambda_M": self.lambda_M, "inflate": self.params.inflate}
