"""The `Controller` base of robctl/controllers/base.py, seen from a minimal subclass: defaults and life cycle."""

from __future__ import annotations

from typing import Literal

import numpy as np
import pytest
from law_reference import experiment
from test_printed_laws import spec_for

from robctl.controllers.base import (
    BoundingController,
    Controller,
    ControllerParams,
    ControllerTags,
    Measurement,
    NoState,
    ReferenceSample,
)


class EchoParams(ControllerParams):
    kind: Literal["echo"] = "echo"


class Echo(Controller):
    """command = q + t, one signal holding q̇_d."""

    Params = EchoParams

    def __init__(self, params: EchoParams, ctx) -> None:
        super().__init__(params, ctx)
        self.dq_d = self.add_signal("dq_d", (self.n,))

    def compute(self, t: float, meas: Measurement, ref: ReferenceSample) -> None:
        self.command[:] = meas.q + t
        self.dq_d[:] = ref.dq


class Bare(ControllerParams):
    """Parameters without a ``kind`` (a plugin's)."""


def context():
    return experiment(spec_for({"kind": "pd"}, nominal="center", uncertainty={})).controller_context()


def test_display_name_is_the_label_else_the_kind_else_the_class_name():
    assert EchoParams(label="mine").display_name == "mine"
    assert EchoParams().display_name == "echo"
    assert Bare().display_name == "Bare"
    assert Bare(label="b").display_name == "b"


def test_a_new_controller_has_zero_buffers_and_the_documented_defaults():
    ctx = context()
    params = EchoParams()
    ctrl = Echo(params, ctx)
    assert ctx.n == ctx.robot.n == 2
    assert ctrl.params is params and ctrl.ctx is ctx and ctrl.n == 2
    assert ctrl.command.dtype == float and np.array_equal(ctrl.command, np.zeros(2))
    assert ctrl.torque_command is None and ctrl.state is None
    assert list(ctrl.signals) == ["dq_d"] and np.array_equal(ctrl.signals["dq_d"], np.zeros(2))
    assert ctrl.constants() == {} and ctrl.state_box() is None and not isinstance(ctrl, BoundingController)
    assert ctrl.signal_units == {"dq_d": ""} and ctrl.tags is Echo.tags == ControllerTags()


def test_step_needs_reset_and_returns_views_of_the_buffers():
    ctrl = Echo(EchoParams(), context())
    meas = Measurement(np.array([0.1, 0.2]), np.zeros(2), np.full(2, np.nan))
    ref = ReferenceSample(np.zeros(2), np.array([0.5, -0.5]), np.zeros(2), np.zeros(2))
    with pytest.raises(RuntimeError) as err:
        ctrl.step(0.0, meas, ref)
    assert str(err.value) == "Echo.step called before reset()"
    ctrl.reset()
    assert ctrl.state == NoState()
    out = ctrl.step(1.0, meas, ref)
    assert out.command is ctrl.command and out.signals is ctrl.signals
    np.testing.assert_array_equal(out.command, [1.1, 1.2])
    np.testing.assert_array_equal(out.signals["dq_d"], [0.5, -0.5])
    assert ctrl.step(2.0, meas, ref) is out and out.command[0] == 2.1
