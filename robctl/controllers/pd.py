"""PD control, optionally with nominal gravity compensation.

u = KP e + KD ė (+ g0(q)),  e = q_des - q  (seed 001_061f90cfaac33ab3.txt, Sec. II-B
sign convention). The PD baseline of seed 000_3b4f5ed51169e167.txt §4 (which
reports it unstable under its unstructured uncertainty) is this law with
``gravity_compensation: false``.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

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


class PDParams(ControllerParams):
    """Gains of `PD`."""

    kind: Literal["pd"] = "pd"
    kp: PerJoint = Field(100.0, description="position gain, N·m/rad (scalar or per joint)")
    kd: PerJoint = Field(20.0, description="velocity gain, N·m·s/rad")
    gravity_compensation: bool = Field(False, description="add the nominal gravity torque g0(q)")


class PD(Controller):
    """Independent-joint PD, u = KP e + KD ė [+ g0(q)], N·m."""

    Params = PDParams
    tags = ControllerTags(description="PD, optionally with nominal gravity compensation")

    def __init__(self, params: PDParams, ctx: ControllerContext) -> None:
        super().__init__(params, ctx)
        self.kp, self.kd = positive_per_joint({"kp": params.kp, "kd": params.kd}, self.n, allow_zero=True)
        self.e = self.add_signal("e", (self.n,), unit="rad")
        self._de = np.zeros(self.n)

    def compute(self, t: float, meas: Measurement, ref: ReferenceSample) -> None:
        np.subtract(ref.q, meas.q, out=self.e)
        np.multiply(self.kp, self.e, out=self.command)
        de = np.subtract(ref.dq, meas.dq, out=self._de)
        de *= self.kd
        self.command += de
        if self.params.gravity_compensation:
            self.command += self.ctx.nominal.gravity(meas.q)
