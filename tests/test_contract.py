"""One battery of contract checks over every registered controller (cf. sklearn's estimator_checks).

Each kind of `robctl.controllers.REGISTRY` is built on a small natural robot
— planar2 (0–0.5 kg payload, a disturbance box) for torque controllers, rled1
(its sidecar's link and motor set) for voltage controllers — from its default
parameters, and checked against the interface of `robctl.controllers.base`
and the house conventions: strict frozen parameters, step before reset raises, finite
(n,) commands, fixed signal buffers, unmutated inputs, reset and rebuild
reproduce a run, no true plant in the context, cited and documented sources.
"""

from __future__ import annotations

import functools
import inspect
import json
import re
import sys

import numpy as np
import pytest
from pydantic import BaseModel, ValidationError

from robctl.controllers import REGISTRY, ControllerParams, Measurement, ReferenceSample
from robctl.experiment import Experiment, build_experiment
from robctl.plain import to_plain
from robctl.robots import Dynamics
from robctl.spec import spec_from_data

KINDS = sorted(REGISTRY)
STEPS = 25
CHANNELS = ("q", "dq", "tau", "current")

SPECS = {
    "planar2": {
        "name": "contract", "robot": "planar2",
        "uncertainty": {"payload": {"link": "tool", "mass": [0.0, 0.5]}, "disturbance": {"bound": 0.2}},
        "nominal": "center", "plant": "upper",
        "trajectory": {"kind": "sinusoid", "amplitude": [0.5, 0.4], "omega": [2.0, 3.0], "duration": 0.05},
        "controller": {"kind": "pd"},
    },
    "rled1": {  # the sidecar's set: viscous, armature, payload, R, L, K_B, K_T
        "name": "contract", "robot": "rled1", "nominal": "center",
        "plant": {"vertex": [-1, 1, 1, 1, -1, -1, -1]},
        "trajectory": {"kind": "sinusoid", "offset": 1.0, "amplitude": 1.0, "omega": 1.0, "duration": 0.05},
        "controller": {"kind": "rled_passivity_observer"},
    },
}


def robot_for(kind: str) -> str:
    """The natural small robot of a controller kind."""
    return "rled1" if REGISTRY[kind].command_kind == "voltage" else "planar2"


@functools.lru_cache(maxsize=None)
def experiment(robot: str) -> Experiment:
    """The (cached) experiment whose context the controllers are built in."""
    return build_experiment(spec_from_data(SPECS[robot], None, "<contract>", None))


def build(kind: str):
    """A controller of ``kind`` from default parameters, and its experiment."""
    exp = experiment(robot_for(kind))
    cls = REGISTRY[kind]
    return cls(cls.Params(), exp.controller_context()), exp


def inputs(exp: Experiment, controller, k: int) -> tuple[Measurement, ReferenceSample]:
    """Sample k: the reference plus a small deterministic error; unmeasured channels NaN (as the sensors do)."""
    n, ref = exp.robot.n, exp.reference
    j = np.arange(n)
    meas = Measurement(q=ref.q[k] + 0.02 * np.sin(0.3 * k + j), dq=ref.dq[k] + 0.05 * np.cos(0.2 * k + j),
                       tau=np.full(n, 0.5), current=np.full(n, 0.3) if exp.plant_motors is not None else None)
    for channel in CHANNELS:
        if channel not in controller.measures and getattr(meas, channel) is not None:
            getattr(meas, channel)[:] = np.nan
    sample = ReferenceSample(ref.q[k].copy(), ref.dq[k].copy(), ref.ddq[k].copy(), ref.dddq[k].copy())
    return meas, sample


def run_log(controller, exp: Experiment) -> list[dict[str, np.ndarray]]:
    """reset(), then STEPS steps; copies of command and signals per step."""
    controller.reset()
    log = []
    for k in range(STEPS):
        meas, ref = inputs(exp, controller, k)
        out = controller.step(exp.time[k], meas, ref)
        log.append({"command": out.command.copy(), **{name: np.copy(v) for name, v in out.signals.items()}})
    return log


@pytest.mark.parametrize("kind", KINDS)
def test_params_are_frozen_strict_and_round_trip(kind):
    cls = REGISTRY[kind]
    assert issubclass(cls.Params, ControllerParams)
    config = cls.Params.model_config
    assert config.get("frozen") and config.get("extra") == "forbid" and config.get("allow_inf_nan") is False
    params = cls.Params()
    assert params.kind == kind and params.display_name == kind
    with pytest.raises(ValidationError):
        params.label = "renamed"
    with pytest.raises(ValidationError, match="not_a_gain"):
        cls.Params(not_a_gain=1.0)
    with pytest.raises(ValidationError):
        cls.Params(kind="some_other_kind")
    clone = cls.Params.model_validate(params.model_dump())  # sklearn clone: get_params → constructor
    assert clone == params
    assert cls.description and "\n" not in cls.description
    assert cls.command_kind in ("torque", "voltage")
    assert set(cls.measures) <= set(CHANNELS) and "q" in cls.measures


@pytest.mark.parametrize("kind", KINDS)
def test_step_before_reset_raises(kind):
    controller, exp = build(kind)
    meas, ref = inputs(exp, controller, 0)
    with pytest.raises(RuntimeError, match="reset"):
        controller.step(0.0, meas, ref)


@pytest.mark.parametrize("kind", KINDS)
def test_steps_give_finite_commands_and_fixed_signals(kind):
    controller, exp = build(kind)
    n = exp.robot.n
    buffers = dict(controller.signals)  # the simulator captures these objects before reset()
    shapes = {name: np.shape(buf) for name, buf in buffers.items()}
    controller.reset()
    for k in range(STEPS):
        meas, ref = inputs(exp, controller, k)
        arrays = [a for a in (meas.q, meas.dq, meas.tau, meas.current, ref.q, ref.dq, ref.ddq, ref.dddq)
                  if a is not None]
        before = [np.copy(a) for a in arrays]
        out = controller.step(exp.time[k], meas, ref)
        after = arrays
        for old, new in zip(before, after):
            np.testing.assert_array_equal(old, new, err_msg=f"{kind} mutated its inputs")
        assert out.command.shape == (n,) and out.command.dtype == np.float64
        assert np.all(np.isfinite(out.command)), (kind, k, out.command)
        assert out.command is controller.command
        assert list(out.signals) == list(buffers), f"{kind}: signal names changed"
        for name, buf in buffers.items():
            assert out.signals[name] is buf, f"{kind}: signal {name} rebound (the log would go stale)"
            assert np.shape(buf) == shapes[name] and np.all(np.isfinite(buf)), (kind, name, buf)
        if controller.bounds_perturbation:
            assert np.all(buffers["perturbation_lower"] <= buffers["perturbation_upper"])
            point = controller.perturbation_point()
            assert len(point) == 4 and all(np.shape(x) == (n,) and np.all(np.isfinite(x)) for x in point)
    assert controller.bounds_perturbation == ({"perturbation_lower", "perturbation_upper"} <= set(buffers))
    json.dumps(to_plain(controller.constants()))  # constants are logged and shown


@pytest.mark.parametrize("kind", KINDS)
def test_reset_and_rebuild_reproduce_the_run(kind):
    controller, exp = build(kind)
    first = run_log(controller, exp)
    again = run_log(controller, exp)
    rebuilt = run_log(build(kind)[0], exp)
    for k, (a, b, c) in enumerate(zip(first, again, rebuilt)):
        for name in a:
            np.testing.assert_array_equal(a[name], b[name], err_msg=f"{kind}: reset kept state ({name}, step {k})")
            np.testing.assert_array_equal(a[name], c[name], err_msg=f"{kind}: rebuild differs ({name}, step {k})")
    # the commands vary along the run: a constant log would make the comparison vacuous
    assert any(not np.array_equal(first[0]["command"], entry["command"]) for entry in first)


def _holds_plant(value, exp: Experiment, depth: int = 0) -> bool:
    """True if ``value`` is, or (two levels deep) holds, the true plant or its parameters."""
    plant, motors = exp.plant, exp.plant_motors
    if value is plant or (motors is not None and value is motors):
        return True
    if isinstance(value, Dynamics) and np.array_equal(value.theta, plant.theta):
        return True
    if motors is not None and type(value) is type(motors) and np.array_equal(value.vector(), motors.vector()):
        return True
    if depth >= 2:
        return False
    if isinstance(value, dict):
        children = list(value.values())
    elif isinstance(value, (list, tuple)):
        children = list(value)
    elif hasattr(value, "__dict__") and (depth == 0 or type(value).__module__.startswith("robctl")):
        children = list(vars(value).values())
    else:
        return False
    return any(_holds_plant(child, exp, depth + 1) for child in children)


@pytest.mark.parametrize("kind", KINDS)
def test_context_and_controller_hold_no_true_plant(kind):
    controller, exp = build(kind)
    assert not np.array_equal(exp.plant.theta, exp.nominal.theta)  # else the check is vacuous
    ctx = controller.ctx
    assert not [name for name in dir(ctx) if "plant" in name.lower()]
    assert ctx.nominal is not exp.nominal and ctx.nominal.model is not exp.plant.model
    assert not _holds_plant(ctx, exp)
    assert not _holds_plant(controller, exp)


SEED_CITATION = re.compile(r"seeds/00\d_|seed 00\d")
PLACE_CITATION = re.compile(r"eq\.|§|\bSec\.|\bFig\.|\bproperty P\d|\bAssumption")


@pytest.mark.parametrize("kind", KINDS)
def test_module_docstring_cites_seed_and_equation(kind):
    doc = sys.modules[REGISTRY[kind].__module__].__doc__ or ""
    assert SEED_CITATION.search(doc), f"{kind}: module docstring cites no seed file"
    assert PLACE_CITATION.search(doc), f"{kind}: module docstring cites no equation or section"


@pytest.mark.parametrize("kind", KINDS)
def test_every_params_field_is_documented(kind):
    """Each field has a description, or is quoted (```name``) in the docstring of a class it comes from."""
    params_cls = REGISTRY[kind].Params
    docs = [inspect.getdoc(c) or "" for c in params_cls.__mro__ if issubclass(c, BaseModel) and c is not BaseModel]
    missing = [name for name, info in params_cls.model_fields.items()
               if not info.description and not any(re.search(rf"`{re.escape(name)}\b", doc) for doc in docs)]
    assert not missing, f"{kind}: undocumented parameters {missing}"
