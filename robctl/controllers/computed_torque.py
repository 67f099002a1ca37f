"""Computed torque (inverse dynamics) control with a PD outer loop.

u = M0(q) y + n0(q, q̇),  y = q̈_d + KD ė + KP e,
the nominal-model inverse-dynamics law of seed 001_061f90cfaac33ab3.txt eq. (4)
without the robust term v_ID (and seed 003_9cfbf1fee71bece6.txt eq. (10) with
u0 = 0). n0 includes nominal Coriolis, gravity and friction.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import pinocchio as pin
from pydantic import Field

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


class ComputedTorqueParams(ControllerParams):
    """Gains of `ComputedTorque` (defaults: critically damped at 10 rad/s)."""

    kind: Literal["computed_torque"] = "computed_torque"
    kp: PerJoint = Field(100.0, description="outer-loop position gain, 1/s²")
    kd: PerJoint = Field(20.0, description="outer-loop velocity gain, 1/s")


class ComputedTorque(Controller):
    """u = M0(q)(q̈_d + KD ė + KP e) + n0(q, q̇), N·m, computed as one nominal RNEA call."""

    Params = ComputedTorqueParams
    tags = ControllerTags(description="nominal inverse dynamics + PD outer loop (computed torque)")

    def __init__(self, params: ComputedTorqueParams, ctx: ControllerContext) -> None:
        super().__init__(params, ctx)
        self.kp, self.kd = positive_per_joint({"kp": params.kp, "kd": params.kd}, self.n)
        nominal = ctx.nominal
        self._model, self._data = nominal.model, nominal.model.createData()
        self.e = self.add_signal("e", (self.n,), unit="rad")
        self.y, self._de = np.zeros(self.n), np.zeros(self.n)
        self._friction = InPlaceFriction(nominal)

    def compute(self, t: float, meas: Measurement, ref: ReferenceSample) -> None:
        """u = M0(q) y + n0(q, q̇) with y = q̈_d + KD ė + KP e, into the command buffer (no temporaries)."""
        y, de = self.y, self._de
        np.subtract(ref.q, meas.q, out=self.e)
        np.subtract(ref.dq, meas.dq, out=de)
        np.multiply(self.kp, self.e, out=y)
        de *= self.kd
        y += de
        y += ref.ddq
        self.command[:] = pin.rnea(self._model, self._data, meas.q, meas.dq, y)
        if self._friction.active:
            self.command += self._friction(meas.dq)
