"""An example robctl controller plugin: PD plus the nominal gravity.

τ = Kp (q_d − q) + Kd (q̇_d − q̇) + ĝ(q), the PD law with gravity compensation
(seed 001_061f90cfaac33ab3.txt, Sec. II-B sign convention; robctl's built-in
``pd`` with ``gravity_compensation: true``). ĝ is the *nominal* model's
gravity: a controller never sees the true plant.

Use it in a spec as ``kind: my_pd`` once installed (entry point), or as
``kind: my_controller:MyPD`` with the package importable.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from robctl import Controller, ControllerParams, Measurement, ReferenceSample
from robctl.controllers.base import CapabilityTags, ControllerTags


class MyPDParams(ControllerParams):
    """Gains of `MyPD` (need not declare ``kind``: robctl adds it)."""

    kp: float = Field(100.0, gt=0, description="position gain, N·m/rad")
    kd: float = Field(20.0, ge=0, description="velocity gain, N·m·s/rad")


class MyPD(Controller):
    """PD with nominal gravity compensation."""

    Params = MyPDParams
    tags = ControllerTags(
        description="PD with nominal gravity (example plugin)", capability=CapabilityTags(measures=("q", "dq"))
    )

    def __init__(self, params: MyPDParams, ctx) -> None:
        super().__init__(params, ctx)
        self.e = self.add_signal("e", (self.n,), unit="rad")  # logged as /controller/e
        self._de = np.zeros(self.n)  # scratch: compute allocates nothing

    def compute(self, t: float, meas: Measurement, ref: ReferenceSample) -> None:
        """τ = kp (q_d − q) + kd (q̇_d − q̇) + ĝ(q), N·m, into ``self.command``."""
        np.subtract(ref.q, meas.q, out=self.e)
        np.multiply(self.e, self.params.kp, out=self.command)
        np.subtract(ref.dq, meas.dq, out=self._de)
        self._de *= self.params.kd
        self.command += self._de
        self.command += self.ctx.nominal.gravity(meas.q)
