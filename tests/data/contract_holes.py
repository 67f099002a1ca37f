"""Third-party controllers for the contract tests (tests/test_contract_holes.py): broken ones and a correct one.

The law of each is the PD law with nominal gravity compensation, τ = Kp e + Kd ė + ĝ(q)
(Kelly, Santibáñez and Loría (2005), Control of Robot Manipulators in Joint Space, Springer, §7.1),
broken on purpose where the class docstring says so. None cites a seed of this project.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import Field

from robctl import Controller, ControllerParams
from robctl.controllers.base import CapabilityTags, ControllerTags

NAN_FROM_STEP = 100
"""`LateNaN` turns NaN at this step (0-based)."""
INTEGRATE_FROM_S = 0.05
"""`ForgetfulReset` integrates the error from this time on, s (well inside the contract horizon)."""


class PaperPDParams(ControllerParams):
    """Gains of the PD controllers below."""

    kp: float = Field(300.0, gt=0, description="position gain, N·m/rad")
    kd: float = Field(30.0, ge=0, description="velocity gain, N·m·s/rad")


class PaperPD(Controller):
    """A correct third-party controller: PD with nominal gravity, citing a paper (not a seed)."""

    Params = PaperPDParams
    tags = ControllerTags(
        description="PD with nominal gravity (Kelly et al. 2005)", capability=CapabilityTags(measures=("q", "dq"))
    )

    def __init__(self, params, ctx):
        super().__init__(params, ctx)
        self._de = np.zeros(ctx.n)  # buffers allocated once: compute allocates nothing

    def compute(self, t, meas, ref):
        np.subtract(ref.q, meas.q, out=self.command)
        self.command *= self.params.kp
        np.subtract(ref.dq, meas.dq, out=self._de)
        self._de *= self.params.kd
        self.command += self._de
        self.command += self.ctx.nominal.gravity(meas.q)


class LateNaN(PaperPD):
    """Broken: the command turns NaN from step `NAN_FROM_STEP` on (late in the contract horizon)."""

    tags = PaperPD.tags.replace(description="NaN after step 100")

    def initial_state(self):
        return Steps()

    def compute(self, t, meas, ref):
        super().compute(t, meas, ref)
        if self.state.done >= NAN_FROM_STEP:
            self.command[:] = np.nan
        self.state.done += 1


@dataclass
class Steps:
    """`LateNaN`'s per-run state: steps done."""

    done: int = 0


class ForgetfulResetParams(PaperPDParams):
    """Gains of `ForgetfulReset`."""

    ki: float = Field(2000.0, ge=0, description="integral gain, N·m/(rad·s)")


class ForgetfulReset(PaperPD):
    """Broken: PID whose reset() forgets to zero the integrator (integral action starts at `INTEGRATE_FROM_S`)."""

    Params = ForgetfulResetParams
    tags = PaperPD.tags.replace(description="PID with an incomplete reset")

    def __init__(self, params, ctx):
        super().__init__(params, ctx)
        self.integral = np.zeros(ctx.n)  # zeroed here only: reset() forgets it

    def compute(self, t, meas, ref):
        super().compute(t, meas, ref)
        if t >= INTEGRATE_FROM_S:
            np.subtract(ref.q, meas.q, out=self._de)
            self._de *= self.ctx.dt
            self.integral += self._de
        np.multiply(self.params.ki, self.integral, out=self._de)
        self.command += self._de


class Abstract(Controller):
    """Broken: forgets to implement compute (an abstract class)."""

    Params = PaperPDParams
    tags = ControllerTags(description="abstract")


class Marked(PaperPD):
    """A controller whose texts carry Rich markup and an emoji code, to be printed verbatim."""

    tags = PaperPD.tags.replace(description="PD [bold]x[/] :x: [/] raises:X:")
