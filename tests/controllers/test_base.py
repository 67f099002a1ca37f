"""The `Controller` base of robctl/controllers/base.py, seen from a minimal subclass: defaults and life cycle."""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
import pytest

from robctl.controllers.base import (
    BoundingController,
    Controller,
    ControllerParams,
    ControllerTags,
    Measurement,
    NoState,
    ReferenceSample,
    TheoryTags,
)
from tests.helpers import spec_for
from tests.law_reference import experiment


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


def test_a_class_with_the_old_flat_attributes_is_refused_naming_the_new_spelling():
    with pytest.raises(TypeError) as err:

        class Old(Controller):  # robctl < 0.2 style
            Params = EchoParams
            description = "old style"
            measures = ("q",)

            def compute(self, t, meas, ref):
                pass

    message = str(err.value)
    assert "Old sets the class attribute(s) description, measures" in message
    assert "tags = ControllerTags(description=...)" in message
    assert "CapabilityTags(measures=...)" in message
    with pytest.raises(TypeError, match="must be a robctl ControllerTags"):

        class Wrong(Controller):
            tags: ClassVar = {"description": "a dict"}

            def compute(self, t, meas, ref):
                pass


def test_tags_and_signals_are_fixed_once_built():
    class Tagged(Echo):
        tags = ControllerTags(description="tagged", theory=TheoryTags(ultimate_signal="dq_d"))

        def __init__(self, params, ctx):
            super().__init__(params, ctx)
            self.tags = self.tags.replace(theory={"ultimate_bound": 2.0 * self.n})

    ctrl = Tagged(EchoParams(), context())
    assert ctrl.tags.theory == TheoryTags(ultimate_signal="dq_d", ultimate_bound=4.0)
    assert Tagged.tags.theory.ultimate_bound != 4.0 and Echo.tags == ControllerTags()  # the class's are untouched
    with pytest.raises(AttributeError, match="fixed once the controller is built"):
        ctrl.tags = ControllerTags()
    with pytest.raises(RuntimeError, match="after construction"):
        ctrl.add_signal("late")
    with pytest.raises(TypeError):
        ctrl.signals["sneaked"] = np.zeros(2)  # the one way to register a signal is add_signal
    with pytest.raises(TypeError):
        ctrl.tags.logging.constant_units["x"] = ""


def test_reset_makes_a_fresh_state_object_each_run():
    from robctl.controllers import REGISTRY

    ctx = context()
    ctrl = REGISTRY["adaptive_sliding_mode"](REGISTRY["adaptive_sliding_mode"].Params(), ctx)
    ctrl.reset()
    first = ctrl.state
    first.k_hat += 1.0
    ctrl.reset()
    assert ctrl.state is not first and type(ctrl.state).__name__ == "AdaptiveSlidingModeState"
    np.testing.assert_array_equal(ctrl.state.k_hat, ctrl.k_hat0)
    assert ctrl.state.k_hat is not ctrl.k_hat0  # the estimates never alias the constants


def test_a_bounding_controller_registers_its_bound_as_signals_with_units():
    from robctl.controllers import REGISTRY

    ctx = experiment(spec_for({"kind": "ia_pb"}, nominal="center")).controller_context()
    ctrl = REGISTRY["ia_pb"](REGISTRY["ia_pb"].Params(bounds="sampling", bound_samples=20), ctx)
    assert isinstance(ctrl, BoundingController) and ctrl.tags.theory.bound_method == "sampling"
    assert ctrl.signals["perturbation_lower"] is ctrl.perturbation_lower is ctrl.bound.lower
    assert ctrl.signals["perturbation_upper"] is ctrl.perturbation_upper is ctrl.bound.upper
    assert ctrl.signal_units["perturbation_lower"] == ctrl.signal_units["perturbation_upper"] == "N*m"
    assert REGISTRY["ia_pb"].tags.theory.bound_method is None  # set by add_bound, on the instance


def test_a_plugin_written_for_the_flat_attributes_does_not_load_and_says_why(tmp_path, monkeypatch):
    from robctl.controllers import controller_class
    from robctl.errors import SpecError

    (tmp_path / "old_style_plugin.py").write_text(
        "from robctl import Controller, ControllerParams\n\n"
        "class Old(Controller):\n"
        "    Params = ControllerParams\n"
        "    command_kind = 'torque'\n\n"
        "    def compute(self, t, meas, ref):\n"
        "        pass\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(SpecError) as err:
        controller_class("old_style_plugin:Old")
    assert "command_kind" in err.value.message and "CapabilityTags(command_kind=...)" in err.value.message


def test_a_built_controller_copies_with_its_own_buffers_and_state():
    import copy
    import pickle

    from robctl.controllers import REGISTRY

    ctx = context()
    ctrl = REGISTRY["adaptive_sliding_mode"](REGISTRY["adaptive_sliding_mode"].Params(), ctx)
    ctrl.reset()
    meas = Measurement(np.array([0.1, 0.2]), np.array([0.3, -0.1]), np.full(2, np.nan))
    ref = ReferenceSample(np.zeros(2), np.array([0.5, -0.5]), np.zeros(2), np.zeros(2))
    twin = copy.deepcopy(ctrl)
    assert twin.state is not ctrl.state and twin.signals["k_hat"] is twin.k_hat is not ctrl.k_hat
    assert repr(twin.tags) == repr(ctrl.tags) == repr(pickle.loads(pickle.dumps(ctrl.tags)))  # (NaN bound)
    a, b = ctrl.step(0.5, meas, ref), twin.step(0.5, meas, ref)
    assert b.command is twin.command and b.signals is twin.signals
    np.testing.assert_array_equal(a.command, b.command)
    np.testing.assert_array_equal(ctrl.state.k_hat, twin.state.k_hat)
    with pytest.raises(AttributeError):
        twin.tags = ControllerTags()
