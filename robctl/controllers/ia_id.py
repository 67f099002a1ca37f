"""Interval-arithmetic inverse-dynamics (IA-ID) robust control.

Source: seed 001_061f90cfaac33ab3.txt (Giusti, Liu, Althoff), §III-A:
u = M0(q) y + n0(q, q̇) − v_ID (eq. (4)), y = q̈_d + KD ė + KP e,
v_ID = −κP ‖ρ([Φ_ID])‖² Bᵀ P ξ (eq. (17)), ξ = (e, ė) (eq. (11)),
A, B of eq. (12), P from Aᵀ P + P A = −Q (eq. (13)), ρ of eq. (8) over
[Φ_ID] = w_ID(q, q̇, y, Δ0, [Δ], [d]) (eq. (7)), computed by robctl/bounds.py.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
import pinocchio as pin
from pydantic import Field

from ..bounds import BoundSettings, perturbation_bound
from ..errors import SpecError
from ..kernels.compiled import compile_kernel
from ..kernels.friction import InPlaceFriction
from ..kernels.lyapunov import lyapunov_matrix
from ..kernels.tracking_errors import (
    OUTER_LOOP_SIGNATURE,
    ROBUST_COMMAND_SIGNATURE,
    outer_loop_acceleration,
    robust_command,
)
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
    positive_per_joint,
)


class IaIdParams(ControllerParams, BoundSettings):
    """Parameters of `IaInverseDynamics`; defaults are seed 001's §IV-B gains (eq. (38), κP = 3)."""

    kind: Literal["ia_id"] = "ia_id"
    kp: PerJoint = Field(225.0, description="KP, 1/s²")
    kd: PerJoint = Field(19.5, description="KD, 1/s")
    q_weights: list[float] = Field(
        [10.0, 1.0], min_length=2, description="Q = diag: 2 values (e block, ė block) or 2n values"
    )
    kappa_p: float = Field(3.0, gt=0, description="κP of eq. (17), 1/(N·m)²")


class IaInverseDynamics(Controller, BoundingController):
    """IA-ID: u = M0 y + n0 + κP ‖ρ‖² (P21 e + P22 ė), N·m (seed 001 eq. (4), (17)).

    Bᵀ P ξ = P21 e + P22 ė with P partitioned in n×n blocks. The perturbation
    w_ID = M~ y + n~ − d of eq. (7) is the passivity form at v_a = q̇,
    a_a = y, so `perturbation_point` is (q, q̇, q̇, y): the simulator's true
    perturbation needs no acceleration.
    """

    Params = IaIdParams
    tags = ControllerTags(
        description="interval-arithmetic inverse dynamics, GUUB (Giusti et al., seed 001 eq. (4), (17))",
        logging=LoggingTags(
            constant_units={
                "P_eig_min": "eigenvalue of the Lyapunov P (weights ξ = (e, ė))",
                "P_eig_max": "eigenvalue of the Lyapunov P (weights ξ = (e, ė))",
                "inflate": "",
            }
        ),
    )

    def __init__(self, params: IaIdParams, ctx: ControllerContext) -> None:
        super().__init__(params, ctx)
        n = self.n
        self.kp, self.kd = positive_per_joint({"kp": params.kp, "kd": params.kd}, n)
        self.q_diag = lyapunov_weights(params.q_weights, n)
        self.P = lyapunov_matrix(self.kp, self.kd, self.q_diag)  # > 0: A is Hurwitz for kp, kd > 0, Q > 0
        self.P21, self.P22 = self.P[n:, :n].copy(), self.P[n:, n:].copy()
        nominal = ctx.nominal
        self._model, self._data, self._friction = nominal.model, nominal.model.createData(), InPlaceFriction(nominal)
        self.bound = perturbation_bound(ctx.robot, ctx.uncertainty, nominal.theta, params)
        self._rows = np.zeros((3, n))  # e, ė, y (robctl.kernels.tracking_errors)
        self.e, self.de, self.y = self._rows
        self._outer_loop = compile_kernel(outer_loop_acceleration, OUTER_LOOP_SIGNATURE)
        self._command = compile_kernel(robust_command, ROBUST_COMMAND_SIGNATURE)
        self.add_signal("e", unit="rad", buffer=self.e)
        self.add_bound(self.bound.lower, self.bound.upper, params.bounds)  # the bound's own buffers, no copy
        self.rho_norm = self.add_signal("rho_norm", unit="N*m")
        self.z = np.zeros(n)
        self._q, self._dq, self._tmp, self._rnea = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)

    def compute(self, t: float, meas: Measurement, ref: ReferenceSample) -> None:
        e, de, y, z, tmp, bound = self.e, self.de, self.y, self.z, self._tmp, self.bound
        self._outer_loop(meas.q, meas.dq, ref.q, ref.dq, ref.ddq, self.kp, self.kd, self._rows)  # eq. (4)
        self._q, self._dq = meas.q, meas.dq  # no copy: read within this sample (perturbation_point)
        bound.inverse_dynamics(self._q, self._dq, y)
        rho2 = float(bound.rho.dot(bound.rho))
        self.rho_norm[()] = math.sqrt(rho2)
        np.dot(self.P21, e, out=z)
        np.dot(self.P22, de, out=tmp)
        z += tmp
        nominal = bound.nominal if bound.uses_regressor else self._rnea_nominal(y)  # M0 y + n0
        self._command(nominal, z, self.params.kappa_p * rho2, self.command)

    def _rnea_nominal(self, y: np.ndarray) -> np.ndarray:
        """M0 y + n0 (n,) N·m by RNEA (when the bound built no Y)."""
        self._rnea[:] = pin.rnea(self._model, self._data, self._q, self._dq, y)
        self._rnea += self._friction(self._dq)
        return self._rnea

    def perturbation_point(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(q, q̇, q̇, y) of the last step: w_ID of eq. (7) in passivity form; q, q̇ are the measurement's buffers."""
        return self._q, self._dq, self._dq, self.y

    def constants(self) -> dict[str, Any]:
        """Extreme eigenvalues of P and the set's inflation β."""
        eig = np.linalg.eigvalsh(self.P)
        return {"P_eig_min": float(eig[0]), "P_eig_max": float(eig[-1]), "inflate": self.params.inflate}


def lyapunov_weights(q_weights: list[float], n: int) -> np.ndarray:
    """Diagonal (2n,) of Q in seed 001 eq. (13) from [q_e, q_ė] or 2n entries; SpecError if not positive."""
    w = np.asarray(q_weights, dtype=float)
    if w.size == 2:
        w = np.repeat(w, n)
    if w.shape != (2 * n,):
        raise SpecError(f"expected 2 values (e block, ė block) or {2 * n}, got {w.size}", path="q_weights")
    if np.any(w <= 0):
        raise SpecError("Q must be positive definite: weights > 0", path="q_weights")
    return w
