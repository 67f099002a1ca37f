"""The controller contract: checks every controller must pass (cf. sklearn's ``check_estimator``).

A controller class is built on a small natural robot — planar2 (0–0.5 kg
payload, a disturbance box) for torque controllers, rled1 (its sidecar's link
and motor set) for voltage controllers, or a robot of the caller's choice
(±20 % on every body parameter) — from its default parameters, and checked
against the interface of `robctl.controllers.base`: it can be built,
strict frozen parameters, step before reset raises, finite (n,) commands
and signals over the whole horizon (`HORIZON_S`), fixed signal buffers,
unmutated inputs, reset and rebuild reproduce a run, no growth in
allocated memory along a run and no per-step temporaries (`tracemalloc`),
no true plant in the context or the controller, a cited source and
documented parameters. A torque controller checked on a motor-driven robot
is checked inside its current loop (`robctl.controllers.current_loop`).

`run_contract` runs them all (``robctl check-controller``);
``tests/test_contract.py`` runs each on every built-in controller. A check
raises `ContractError` naming what failed.
"""

from __future__ import annotations

import functools
import inspect
import json
import re
import sys
import tracemalloc
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import BaseModel, ValidationError

from .controllers import BoundingController, Controller, ControllerParams, Measurement, ReferenceSample
from .controllers.base import CHANNELS, CurrentLoopSpec
from .controllers.current_loop import adapt_to_actuators
from .controllers.plugins import abstract_methods
from .experiment import Experiment, build_experiment
from .plain import to_plain
from .robots import Dynamics
from .spec import spec_from_data

STEPS = 25
"""Default steps of `run_log` (a quick reproduction); the checks run the whole horizon."""
HORIZON_S = 0.3
"""Duration of the contract experiments' trajectories, s: 300 steps at 1 kHz, each checked for finiteness."""
ALLOC_WARMUP, ALLOC_STEPS = 50, 400
"""Steps before, and steps over which, traced memory must not grow."""
TEMPORARY_STEPS = 100
"""Steps (after the warm-up) whose temporaries are measured one by one."""
ALLOC_BYTES_PER_STEP = 8.0
"""Largest mean growth of traced memory per step, bytes (a leaked float per step is 24)."""
TEMPORARY_BYTES_PER_STEP = 640
"""Largest rise of the traced-memory peak within one step above its start, bytes, on top of numpy's own
bookkeeping (`numpy_overhead`): room for Python floats and for the arrays Pinocchio's Python bindings
return (a planar2 joint-torque regressor (2, 20): 448 bytes), not for an (n, 64) float64 scratch array
(1 KiB of data for n = 2, plus the array object)."""
LOOP_GAINS = CurrentLoopSpec(kp=5.0, ki=30.0)
"""The current loop a torque controller runs in on a motor-driven robot, V/A and V/(A·s)."""

SPECS: dict[str, dict[str, Any]] = {
    "planar2": {
        "name": "contract",
        "robot": "planar2",
        "uncertainty": {"payload": {"link": "tool", "mass": [0.0, 0.5]}, "disturbance": {"bound": 0.2}},
        "nominal": "center",
        "plant": "upper",
        "trajectory": {"kind": "sinusoid", "amplitude": [0.5, 0.4], "omega": [2.0, 3.0], "duration": HORIZON_S},
        "controller": {"kind": "pd"},
    },
    "rled1": {  # the sidecar's set: viscous, armature, payload, R, L, K_B, K_T
        "name": "contract",
        "robot": "rled1",
        "nominal": "center",
        "plant": {"vertex": [-1, 1, 1, 1, -1, -1, -1]},
        "trajectory": {"kind": "sinusoid", "offset": 1.0, "amplitude": 1.0, "omega": 1.0, "duration": HORIZON_S},
        "controller": {"kind": "rled_passivity_observer"},
    },
}
"""The natural robots' experiments (their controller entry is not used)."""

BOUND_METHODS = ("exact", "interval_rnea", "sampling")
SEED_CITATION = re.compile(r"seeds/00\d_|seed 00\d|\b00\d_[0-9a-f]{16}\.txt")
"""A seed paper of this project: seeds/00N_…, its file name 00N_<hash>.txt, or seed 00N."""
PLACE_CITATION = re.compile(r"eq\.|§|\bSec\.|\bFig\.|\bproperty P\d|\bAssumption")
"""A place in a paper: an equation, section, figure, property or assumption."""
REFERENCE_CITATIONS: dict[str, re.Pattern[str]] = {
    "DOI": re.compile(r"\b10\.\d{4,9}/\S+"),
    "arXiv id": re.compile(r"\barXiv:\s*(?:\d{4}\.\d{4,5}|[a-z-]+(?:\.[A-Z]{2})?/\d{7})", re.IGNORECASE),
    "URL": re.compile(r"\bhttps?://\S+"),
    "Author (Year)": re.compile(
        r"\b[A-Z][\w'’-]+(?:(?:,| and| &)\s+[A-Z][\w'’-]+)*(?:\s+et al\.)?"
        r"(?:\s*\((?:1[89]|20)\d\d[a-z]?\)|,\s*(?:1[89]|20)\d\d[a-z]?\b)"
    ),
    "Author et al.": re.compile(r"\b[A-Z][\w'’-]+ et al\."),
    "References section": re.compile(r"^\s*References\s*\n\s*-{3,}\s*\n\s*\S", re.MULTILINE),
}
"""References other than a seed file, any of which satisfies `check_cites_source`."""


class ContractError(AssertionError):
    """A controller broke the contract (the message says how)."""


@dataclass(frozen=True)
class CheckResult:
    """Outcome of one check: its name, pass/fail and why it failed (``skipped``: not run, counts as failed)."""

    name: str
    passed: bool
    message: str = ""
    skipped: bool = False


@dataclass
class Subject:
    """A controller class under test and the experiment it is built in.

    ``params`` are the class's defaults, with `LOOP_GAINS` as ``current_loop``
    for a torque controller on a motor-driven robot; `build` then wraps the
    controller in its current loop, as the runner does.
    """

    cls: type[Controller]
    exp: Experiment
    params: ControllerParams | None = None

    def build(self) -> Controller:
        """A fresh controller from default parameters (not yet reset), adapted to the robot's actuators."""
        ctx = self.exp.controller_context()
        return adapt_to_actuators(self.cls(self.params or self.cls.Params(), ctx), ctx)


def natural_robot(cls: type[Controller]) -> str:
    """The small robot a controller class is checked on by default."""
    return "rled1" if cls.tags.capability.command_kind == "voltage" else "planar2"


def robot_spec(robot: str) -> dict[str, Any]:
    """Experiment data for ``robot``: a natural robot's, else ±20 % on every body parameter."""
    if robot in SPECS:
        return SPECS[robot]
    return {
        "name": "contract",
        "robot": robot,
        "nominal": "center",
        "plant": "upper",
        "uncertainty": {"scale": 0.2, "disturbance": {"bound": 0.2}},
        "trajectory": {"kind": "sinusoid", "amplitude": 0.1, "omega": 2.0, "duration": HORIZON_S},
        "controller": {"kind": "pd"},
    }


@functools.cache
def experiment(robot: str) -> Experiment:
    """The (cached) experiment whose context controllers are built in on ``robot``."""
    return build_experiment(spec_from_data(robot_spec(robot), None, f"<contract {robot}>", None))


def subject(cls: type[Controller], robot: str | None = None) -> Subject:
    """`Subject` of ``cls`` on ``robot`` (default: `natural_robot`)."""
    exp = experiment(robot or natural_robot(cls))
    loop = exp.plant_motors is not None and cls.tags.capability.command_kind == "torque"
    return Subject(cls, exp, cls.Params(current_loop=LOOP_GAINS) if loop else None)


def _check(condition: bool, message: str) -> None:
    if not condition:
        raise ContractError(message)


def inputs(exp: Experiment, controller: Controller, k: int) -> tuple[Measurement, ReferenceSample]:
    """Sample k: the reference plus a small deterministic error; unmeasured channels NaN (as the sensors do)."""
    n, ref = exp.robot.n, exp.reference
    k = k % len(exp.time)
    j = np.arange(n)
    meas = Measurement(
        q=ref.q[k] + 0.02 * np.sin(0.3 * k + j),
        dq=ref.dq[k] + 0.05 * np.cos(0.2 * k + j),
        tau=np.full(n, 0.5),
        current=np.full(n, 0.3) if exp.plant_motors is not None else None,
    )
    for channel in CHANNELS:
        if channel not in controller.tags.capability.measures and getattr(meas, channel) is not None:
            getattr(meas, channel)[:] = np.nan
    sample = ReferenceSample(ref.q[k].copy(), ref.dq[k].copy(), ref.ddq[k].copy(), ref.dddq[k].copy())
    return meas, sample


def run_log(controller: Controller, exp: Experiment, steps: int = STEPS) -> list[dict[str, np.ndarray]]:
    """reset(), then ``steps`` steps; copies of command and signals per step."""
    controller.reset()
    log = []
    for k in range(steps):
        meas, ref = inputs(exp, controller, k)
        out = controller.step(exp.time[k % len(exp.time)], meas, ref)
        log.append({"command": out.command.copy(), **{name: np.copy(v) for name, v in out.signals.items()}})
    return log


# -- the checks ---------------------------------------------------------------------


def check_instantiable(s: Subject) -> None:
    """The class can be built: not abstract, default parameters valid, ``cls(params, ctx)`` does not raise."""
    missing = abstract_methods(s.cls)
    _check(not missing, f"abstract class: {', '.join(missing)} not implemented")
    try:
        params = s.cls.Params()
    except ValidationError as err:
        fields = sorted({str(e["loc"][0]) for e in err.errors() if e["loc"]})
        raise ContractError(
            f"Params() without arguments fails (every parameter needs a default): "
            f"{', '.join(fields) or err.errors()[0]['msg']}"
        ) from None
    try:
        s.cls(params, s.exp.controller_context())
    except Exception as err:  # noqa: BLE001  (whatever the constructor raised)
        raise ContractError(f"cls(Params(), ctx) raised {type(err).__name__}: {err}") from None


def check_params(s: Subject) -> None:
    """Parameters: a frozen, strict `ControllerParams` model that round-trips; class attributes valid."""
    cls = s.cls
    _check(issubclass(cls.Params, ControllerParams), "Params is not a ControllerParams subclass")
    config = cls.Params.model_config
    _check(
        bool(config.get("frozen")) and config.get("extra") == "forbid" and config.get("allow_inf_nan") is False,
        "Params must be frozen, refuse unknown keys and refuse NaN/inf (inherit ControllerParams' config)",
    )
    params = cls.Params()
    try:
        params.label = "renamed"
    except ValidationError:
        pass
    else:
        raise ContractError("Params accepted an assignment (not frozen)")
    try:
        cls.Params(not_a_gain=1.0)
    except ValidationError:
        pass
    else:
        raise ContractError("Params accepted an unknown key")
    _check(cls.Params.model_validate(params.model_dump()) == params, "Params do not round-trip through model_dump")
    tags = cls.tags
    description, kind, measures = tags.description, tags.capability.command_kind, tags.capability.measures
    _check(bool(description) and "\n" not in description, "tags.description must be one non-empty line")
    _check(kind in ("torque", "voltage"), f"tags.capability.command_kind {kind!r} is not torque/voltage")
    _check(
        set(measures) <= set(CHANNELS) and "q" in measures,
        f"tags.capability.measures {measures} must include 'q' and only name {CHANNELS}",
    )


def check_step_before_reset(s: Subject) -> None:
    """``step`` before ``reset`` raises RuntimeError."""
    controller = s.build()
    meas, ref = inputs(s.exp, controller, 0)
    try:
        controller.step(0.0, meas, ref)
    except RuntimeError as err:
        _check("reset" in str(err), f"step before reset raised without saying 'reset': {err}")
    else:
        raise ContractError("step before reset() did not raise RuntimeError")


def horizon(exp: Experiment) -> int:
    """Steps of the whole contract run: one per sample of the experiment's time grid."""
    return len(exp.time)


def check_outputs(s: Subject) -> None:
    """Over the whole horizon: finite (n,) float64 commands in the same buffer, fixed finite signals, unmutated inputs.

    Every step of `horizon` (300) is checked, so a controller that turns
    non-finite late (an integrator that overflows, a division by a shrinking
    error) fails, naming the step.
    """
    controller, exp = s.build(), s.exp
    n = exp.robot.n
    buffers = dict(controller.signals)  # the simulator captures these objects before reset()
    shapes = {name: np.shape(buf) for name, buf in buffers.items()}
    controller.reset()
    for k in range(horizon(exp)):
        meas, ref = inputs(exp, controller, k)
        arrays = [
            a for a in (meas.q, meas.dq, meas.tau, meas.current, ref.q, ref.dq, ref.ddq, ref.dddq) if a is not None
        ]
        before = [np.copy(a) for a in arrays]
        out = controller.step(exp.time[k], meas, ref)
        for old, new in zip(before, arrays):
            _check(np.array_equal(old, new, equal_nan=True), f"step {k}: the controller mutated its inputs")
        _check(
            out.command.shape == (n,) and out.command.dtype == np.float64,
            f"step {k}: command has shape {out.command.shape}, dtype {out.command.dtype} (want ({n},) float64)",
        )
        _check(bool(np.all(np.isfinite(out.command))), f"step {k}: non-finite command {out.command}")
        _check(out.command is controller.command, "step returned a new command array (fill self.command)")
        _check(list(out.signals) == list(buffers), "signal names changed after construction")
        for name, buf in buffers.items():
            _check(out.signals[name] is buf, f"signal {name} rebound (the log would go stale)")
            _check(
                np.shape(buf) == shapes[name] and bool(np.all(np.isfinite(buf))),
                f"step {k}: signal {name} changed shape or is not finite: {buf}",
            )
        if isinstance(controller, BoundingController):
            _check(
                bool(np.all(controller.perturbation_lower <= controller.perturbation_upper)),
                f"step {k}: perturbation_lower > perturbation_upper",
            )
            point = controller.perturbation_point()
            _check(
                point is not None
                and len(point) == 4
                and all(np.shape(x) == (n,) and np.all(np.isfinite(x)) for x in point),
                f"step {k}: perturbation_point is not four finite ({n},) arrays",
            )
    method = controller.tags.theory.bound_method
    if isinstance(controller, BoundingController):
        _check(
            method in BOUND_METHODS,
            f"tags.theory.bound_method {method!r} is not one of {BOUND_METHODS} (call add_bound in __init__)",
        )
        _check(
            all(
                buffers.get(name) is buf
                for name, buf in zip(
                    controller.BOUND_SIGNALS, (controller.perturbation_lower, controller.perturbation_upper)
                )
            ),
            "the perturbation bound is not registered as signals (call add_bound in __init__)",
        )
    else:
        _check(method is None, f"tags.theory.bound_method is {method!r} but the controller is no BoundingController")
    _check(set(controller.signal_units) == set(buffers), "signals without a unit (register them with add_signal)")
    constants = to_plain(controller.constants())  # logged and shown: plain JSON, every one with a unit
    _check(
        json.loads(json.dumps(constants, allow_nan=False)) == constants,
        "constants() must be plain JSON values (no NaN, no arrays that do not round-trip)",
    )
    missing = sorted(set(constants) - set(controller.tags.logging.constant_units))
    _check(not missing, f"constants without a unit in tags.logging.constant_units: {', '.join(missing)}")


def check_reset_reproduces(s: Subject) -> None:
    """``reset`` forgets the last run and a rebuilt controller gives the same run (commands vary).

    A first run over the whole horizon builds up state (integrators,
    adaptive estimates, filters, counters); after ``reset`` the run must
    repeat it exactly, step by step and signal by signal, and so must a
    freshly built controller. A ``reset`` that forgets to zero some state,
    even state that only starts to change late in the run, fails here.
    """
    controller, steps = s.build(), horizon(s.exp)
    first = run_log(controller, s.exp, steps)
    again, rebuilt = run_log(controller, s.exp, steps), run_log(s.build(), s.exp, steps)
    for k, (a, b, c) in enumerate(zip(first, again, rebuilt)):
        for name in a:
            _check(np.array_equal(a[name], b[name], equal_nan=True), f"reset kept state ({name} differs at step {k})")
            _check(
                np.array_equal(a[name], c[name], equal_nan=True), f"a rebuilt controller differs ({name} at step {k})"
            )
    _check(
        any(not np.array_equal(first[0]["command"], entry["command"], equal_nan=True) for entry in first),
        "the command never changes along the run (the reproduction check would be vacuous)",
    )


def check_no_allocation_growth(s: Subject) -> None:
    """Traced memory does not grow along many steps (nothing kept per step)."""
    controller, exp = s.build(), s.exp
    samples = [inputs(exp, controller, k) for k in range(len(exp.time))]
    times = [float(t) for t in exp.time]
    controller.reset()

    def steps(first: int, count: int) -> None:
        for k in range(first, first + count):
            i = k % len(samples)
            controller.step(times[i], *samples[i])

    was_tracing = tracemalloc.is_tracing()
    if not was_tracing:
        tracemalloc.start()
    try:
        steps(0, ALLOC_WARMUP)
        start = tracemalloc.get_traced_memory()[0]
        steps(ALLOC_WARMUP, ALLOC_STEPS)
        growth = tracemalloc.get_traced_memory()[0] - start
    finally:
        if not was_tracing:
            tracemalloc.stop()
    per_step = growth / ALLOC_STEPS
    _check(
        per_step <= ALLOC_BYTES_PER_STEP,
        f"traced memory grew by {growth} bytes over {ALLOC_STEPS} steps ({per_step:.0f} B/step): "
        "something is kept per step",
    )


@functools.cache
def numpy_overhead(n: int) -> int:
    """Traced bytes numpy itself allocates and frees within one in-place operation on (n,) float64 arrays.

    The larger peak of ``np.multiply(a, b, out=a)`` and ``np.clip(a, lo, hi, out=a)`` (its
    bookkeeping, no array data): about 0.2 and 0.5 KiB for n ≥ 2, and about 1.2 and 1.8 KiB for
    n = 1, where numpy's overlap handling of in-place operations goes through its iterator.
    """
    a, b, lo, hi = np.ones(n), np.ones(n), np.full(n, -2.0), np.full(n, 2.0)
    was_tracing = tracemalloc.is_tracing()
    if not was_tracing:
        tracemalloc.start()
    try:
        worst = 0
        for _ in range(3):
            for op in (lambda: np.multiply(a, b, out=a), lambda: np.clip(a, lo, hi, out=a)):
                op()
                tracemalloc.reset_peak()
                start = tracemalloc.get_traced_memory()[0]
                op()
                worst = max(worst, tracemalloc.get_traced_memory()[1] - start)
    finally:
        if not was_tracing:
            tracemalloc.stop()
    return worst


def check_no_per_step_allocation(s: Subject) -> None:
    """``step`` makes no temporaries: after warm-up, each step's traced-memory peak stays near its start.

    `tracemalloc`'s peak is reset before every one of `TEMPORARY_STEPS`
    steps (`tracemalloc.reset_peak`); the largest rise of the peak above
    the memory traced when the step starts must not exceed
    `TEMPORARY_BYTES_PER_STEP` plus numpy's own bookkeeping for arrays of
    the robot's size (`numpy_overhead`). This catches a scratch array
    allocated and dropped within a step, which `check_no_allocation_growth`
    cannot see.
    """
    controller, exp = s.build(), s.exp
    limit = TEMPORARY_BYTES_PER_STEP + numpy_overhead(exp.robot.n)
    samples = [inputs(exp, controller, k) for k in range(len(exp.time))]
    times = [float(t) for t in exp.time]
    controller.reset()
    step = controller.step
    was_tracing = tracemalloc.is_tracing()
    if not was_tracing:
        tracemalloc.start()
    worst, worst_k = 0, 0
    try:
        for k in range(ALLOC_WARMUP):
            i = k % len(samples)
            step(times[i], *samples[i])
        for k in range(ALLOC_WARMUP, ALLOC_WARMUP + TEMPORARY_STEPS):
            i = k % len(samples)
            t, (meas, ref) = times[i], samples[i]
            tracemalloc.reset_peak()
            start = tracemalloc.get_traced_memory()[0]
            step(t, meas, ref)
            rise = tracemalloc.get_traced_memory()[1] - start
            if rise > worst:
                worst, worst_k = rise, k
    finally:
        if not was_tracing:
            tracemalloc.stop()
    _check(
        worst <= limit,
        f"step {worst_k} allocated {worst} bytes of temporaries (traced-memory peak above the step's start; "
        f"at most {limit} = {TEMPORARY_BYTES_PER_STEP} + numpy's own {limit - TEMPORARY_BYTES_PER_STEP}): "
        "preallocate buffers in __init__ and use out= in compute",
    )


def _holds_plant(value: Any, exp: Experiment, depth: int = 0) -> bool:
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


def check_no_true_plant(s: Subject) -> None:
    """Neither the context nor the controller holds the true plant (or its parameters)."""
    controller, exp = s.build(), s.exp
    _check(not np.array_equal(exp.plant.theta, exp.nominal.theta), "plant equals nominal: the check is vacuous")
    ctx = controller.ctx
    _check(not [name for name in dir(ctx) if "plant" in name.lower()], "the context has a plant attribute")
    _check(
        ctx.nominal is not exp.nominal and ctx.nominal.model is not exp.plant.model,
        "the context shares the experiment's model objects",
    )
    _check(not _holds_plant(ctx, exp), "the context holds the true plant")
    controller.reset()
    _check(not _holds_plant(controller, exp), "the controller holds the true plant")


def check_cites_source(s: Subject) -> None:
    """The module or class docstring cites where the law comes from.

    Any non-empty reference counts: a seed file of this project
    (``seeds/00N_…`` or ``seed 00N``), a DOI (``10.1109/…``), an arXiv id
    (``arXiv:2101.01234``), a URL, a paper as ``Author (Year)``,
    ``Author and Other, Year`` or ``Author et al.``, or a numpydoc
    ``References`` section. Only a seed citation must also name its place
    (``eq.``, ``§``, ``Sec.``, ``Fig.``, a property or an assumption): the seeds
    are in the repository and every law of robctl points at its equation.
    For other references a place is good practice, not required.
    """
    module = sys.modules.get(s.cls.__module__)
    module_doc = (module.__doc__ if module is not None else None) or ""
    doc = module_doc + "\n" + (s.cls.__dict__.get("__doc__") or "")  # the class's own docstring, not inherited
    if SEED_CITATION.search(doc):
        _check(
            bool(PLACE_CITATION.search(doc)),
            "the docstring cites a seed but no equation or section in it (eq., §, Sec., Fig.)",
        )
        return
    _check(
        any(pattern.search(doc) for pattern in REFERENCE_CITATIONS.values()),
        "neither the module nor the class docstring cites a source: give a seed file with its equation "
        "(seeds/00N_… eq. (n)), a DOI, an arXiv id, a URL or a paper (Author (Year), Author et al.)",
    )


def check_params_documented(s: Subject) -> None:
    """Each parameter has a description, or is quoted (```name``) in a docstring of its model."""
    params_cls = s.cls.Params
    docs = [inspect.getdoc(c) or "" for c in params_cls.__mro__ if issubclass(c, BaseModel) and c is not BaseModel]
    missing = [
        name
        for name, info in params_cls.model_fields.items()
        if not info.description and not any(re.search(rf"`{re.escape(name)}\b", doc) for doc in docs)
    ]
    _check(not missing, f"undocumented parameters {missing}")


CHECKS: dict[str, Callable[[Subject], None]] = {
    "instantiable": check_instantiable,
    "params": check_params,
    "step_before_reset": check_step_before_reset,
    "outputs": check_outputs,
    "reset_reproduces": check_reset_reproduces,
    "no_allocation_growth": check_no_allocation_growth,
    "no_per_step_allocation": check_no_per_step_allocation,
    "no_true_plant": check_no_true_plant,
    "cites_source": check_cites_source,
    "params_documented": check_params_documented,
}
"""Check name → check, in the order ``robctl check-controller`` runs them."""

WITHOUT_INSTANCE = frozenset({"instantiable", "params", "cites_source", "params_documented"})
"""Checks that need no built controller: the only ones run when ``instantiable`` fails (the rest are skipped)."""


def run_contract(cls: type[Controller], robot: str | None = None) -> list[CheckResult]:
    """Run every check of `CHECKS` on ``cls``; an exception in a check is its failure.

    Raises
    ------
    SpecError
        ``robot`` is not a robot, or the controller cannot be built on it
        (e.g. a voltage controller on a torque-driven robot).
    """
    s = subject(cls, robot)
    results: list[CheckResult] = []
    for name, check in CHECKS.items():
        if name not in WITHOUT_INSTANCE and any(r.name == "instantiable" and not r.passed for r in results):
            results.append(CheckResult(name, False, "skipped (not instantiable)", skipped=True))
            continue
        try:
            check(s)
        except Exception as err:  # noqa: BLE001  (a failing check, whatever the controller raised)
            message = str(err) if isinstance(err, ContractError) else f"{type(err).__name__}: {err}"
            results.append(CheckResult(name, False, message))
        else:
            results.append(CheckResult(name, True))
    return results
