"""An example robctl controller plugin: PD plus the nominal gravity.

τ = Kp (q_d − q) + Kd (q̇_d − q̇) + ĝ(q), the PD law with gravity compensation
(seed 001_061f90cfaac33ab3.txt, Sec. II-B sign convention; robctl's built-in
``pd`` with ``gravity_compensation: true``). ĝ is the *nominal* model's
gravity: a controller never sees the true plant.

Use it in a spec as ``kind: my_pd`` once installed (entry point), or as
``kind: my_controller:MyPD`` with the package importable.
"""

from __future__ import annotations

from pydantic import Field

from robctl import Controller, ControllerParams, Measurement, ReferenceSample


class MyPDParams(ControllerParams):
    """Gains of `MyPD` (need not declare ``kind``: robctl adds it)."""

    kp: float = Field(100.0, gt=0, description="position gain, N·m/rad")
    kd: float = Field(20.0, ge=0, description="velocity gain, N·m·s/rad")


class MyPD(Controller):
    """PD with nominal gravity compensation."""

    Params = MyPDParams
    description = "PD with nominal gravity (example plugin)"
    measures = ("q", "dq")

    def compute(self, t: float, meas: Measurement, ref: ReferenceSample) -> None:
        """τ = kp (q_d − q) + kd (q̇_d − q̇) + ĝ(q), N·m, into ``self.command``."""
        self.command[:] = (self.params.kp * (ref.q - meas.q) + self.params.kd * (ref.dq - meas.dq)
                           + self.ctx.nominal.gravity(meas.q))
