"""Monte-Carlo campaigns: many true plants × parameter settings × controllers, on Dask.

A campaign turns one spec into independent runs. `plan_campaign` draws the
true plants from the spec's uncertainty set (``random``: uniform in the
generator coefficients; ``vertices``: the 2^k vertices, or a random subset,
then random draws; ``grid``: a regular grid of coefficients), expands
``--sweep`` settings (cartesian product), and writes every (plant, setting, controller) as a
self-contained spec: the plant as ``plant: {delta: [...]}``, the plant's own
``seed`` (sensor noise, disturbance) and a single ``controller:``. The
coefficients span the whole set (`UncertaintySet.generator_names`): the
parameter zonotope's generators, then, on a motor-driven robot, those of the
motor box (R, L, K_B, K_T intervals), so the motors are drawn with the links. Each plant
index has its own `numpy.random.SeedSequence` (``[spec seed, 4, index]``),
spawned into one stream for the plant and one for the run seed, so the
random streams are the same whichever worker runs a task and whatever the
number of workers. All controllers and settings on one plant share the plant
and its noise realisation.

`run_campaign` executes the tasks in-process (one worker) or on
dask.distributed (a `LocalCluster` of single-threaded worker processes, or
an existing scheduler); tasks are submitted with ``pure=False`` and carry
their seeds. A run that fails is recorded with its error and the campaign
goes on. With ``resume`` a run whose file is finished (status ``ok``, or
``diverged`` with a summary: rerunning reproduces it) and whose
``spec_sha256`` matches the task is not run again; stale and partial files
are moved to ``stale/``. The campaign directory holds ``runs/*.h5`` and
``campaign.json`` (plan, per-run metrics table, aggregate statistics),
rewritten as runs complete.
"""

from __future__ import annotations

import contextlib
import copy
import datetime as _dt
import hashlib
import itertools
import json
import math
import os
import re
import shutil
import time as _time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Literal, Sequence

import numpy as np

from . import __version__
from .compare import best_index, plain_value, scalar_score
from .controllers import REGISTRY
from .errors import SpecError
from .experiment import STREAM_MOTORS, STREAM_PLANT, rng_for
from .limits import RunLimits
from .metrics import METRIC_INFO
from .robots import load_robot
from .runlog import read_run
from .spec import ExperimentSpec, LoadedSpec, spec_from_data
from .specio import apply_overrides, did_you_mean
from .uncertainty import build_uncertainty

STREAM_CAMPAIGN = 4
"""SeedSequence key of the campaign's plant draws (after the experiment's four streams)."""
STREAM_VERTICES = 5
"""SeedSequence key of the choice of vertices when fewer than all are asked for."""

PlantMode = Literal["random", "vertices", "grid"]
PLANT_MODES = ("random", "vertices", "grid")
MAX_RUNS = 100_000

TIMING_METRICS = frozenset({"step_time_median_us", "step_time_p99_us", "realtime_factor"})
"""Metrics that depend on the machine and its load (not reproducible between executions)."""

AGGREGATE_METRICS = ("rms_error_rad", "max_error_rad", "max_error_settled_rad", "final_error_rad",
                     "max_torque_Nm", "chattering_Nm_per_s", "bound_soundness", "bound_conservatism")
"""Metrics summarised over plants (median, p95, worst); per-joint ones by their largest joint."""

FINISHED = ("ok", "diverged")
"""Run statuses that are results (rerunning reproduces them); others are rerun on resume."""

CAMPAIGN_FILE = "campaign.json"
SAVE_EVERY_S = 1.0


@dataclass(frozen=True)
class PlantDraw:
    """One true plant of a campaign.

    Attributes
    ----------
    index : int
    delta : list of float or None
        Generator coefficients in [-1, 1]^k; None: the spec's own ``plant:``.
    seed : int
        The runs' ``seed`` (sensor noise and disturbance streams).
    kind : str
        ``spec``, ``random``, ``vertex`` or ``grid``.
    """

    index: int
    delta: list[float] | None
    seed: int
    kind: str


@dataclass(frozen=True)
class RunTask:
    """One run of a campaign: a complete single-controller spec and its file.

    Everything a worker needs travels in the task (spec data, seeds, paths);
    ``execute_task`` is a pure function of it.
    """

    index: int
    plant: int
    group: str
    controller: str
    overrides: tuple[str, ...]
    data: dict[str, Any]
    filename: str
    base_dir: str | None
    path: str
    spec_sha256: str
    limits: RunLimits = RunLimits()


@dataclass
class CampaignPlan:
    """The runs of a campaign and where they go."""

    directory: Path
    spec_name: str
    spec_file: str
    options: dict[str, Any]
    plants: list[PlantDraw]
    settings: list[tuple[str, ...]]
    tasks: list[RunTask]
    notes: list[str] = field(default_factory=list)


@dataclass
class CampaignResult:
    """Records of every run (plan order) and the aggregate statistics per group."""

    plan: CampaignPlan
    records: list[dict[str, Any]]
    aggregate: list[dict[str, Any]]
    ran: int
    skipped: int
    interrupted: bool = False

    @property
    def path(self) -> Path:
        """The ``campaign.json`` file."""
        return self.plan.directory / CAMPAIGN_FILE


# -- planning --------------------------------------------------------------------

def plant_seed_sequence(spec_seed: int, index: int) -> tuple[np.random.SeedSequence, np.random.SeedSequence]:
    """The (plant draw, run seed) streams of plant ``index`` of a campaign with ``spec_seed``."""
    plant_ss, run_ss = np.random.SeedSequence([spec_seed, STREAM_CAMPAIGN, index]).spawn(2)
    return plant_ss, run_ss


def draw_plants(samples: int | None, mode: PlantMode, k: int, spec_seed: int) -> tuple[list[PlantDraw], list[str]]:
    """The campaign's true plants, as coefficients of the set's k generators.

    Parameters
    ----------
    samples : int or None
        Number of plants; None: the spec's own plant (``random``), all
        vertices (``vertices``), or 3 levels per generator (``grid``).
    mode : {"random", "vertices", "grid"}
        ``random``: uniform in [-1, 1]^k; ``vertices``: the 2^k vertices
        (``samples`` distinct ones at random when fewer are asked for), then
        random draws; ``grid``: m = max(2, round(samples^(1/k))) levels per
        generator, m^k plants.
    k : int
        Generator coefficients of the whole set (zonotope and motor box,
        `UncertaintySet.generator_names`).
    spec_seed : int
        The spec's ``seed``.

    Returns
    -------
    plants : list of PlantDraw
    notes : list of str
        What differs from the request (e.g. a grid of 9 for 8 samples).
    """
    notes: list[str] = []
    if samples is not None and samples < 1:
        raise SpecError("must be at least 1", path="--samples")
    if samples is None and mode == "random":
        return [PlantDraw(0, None, spec_seed, "spec")], notes
    if k == 0:
        raise SpecError("the uncertainty set has no generators: every plant would be the same",
                        path="uncertainty")
    deltas: list[tuple[list[float], str]] = []
    if mode == "vertices":
        deltas = [(v, "vertex") for v in _vertices(samples, k, spec_seed, notes)]
    elif mode == "grid":
        m = 3 if samples is None else max(2, int(round(samples ** (1.0 / k))))
        if m**k > MAX_RUNS:
            raise SpecError(f"a grid of {m}^{k} plants is too large", path="--samples")
        levels = np.linspace(-1.0, 1.0, m)
        deltas = [(list(map(float, p)), "grid") for p in itertools.product(levels, repeat=k)]
        if samples is not None and m**k != samples:
            notes.append(f"grid of {m} levels per generator: {m**k} plants (asked for {samples})")
    total = max(len(deltas), samples or 0)
    if deltas and total > len(deltas):
        notes.append(f"{total - len(deltas)} random plant(s) after the {len(deltas)} {mode} plant(s)")
    plants = []
    for i in range(total):
        plant_ss, run_ss = plant_seed_sequence(spec_seed, i)
        if i < len(deltas):
            delta, kind = deltas[i]
        else:
            delta, kind = np.random.default_rng(plant_ss).uniform(-1.0, 1.0, k).tolist(), "random"
        plants.append(PlantDraw(i, delta, int(run_ss.generate_state(1)[0]), kind))
    return plants, notes


def _vertices(samples: int | None, k: int, spec_seed: int, notes: list[str]) -> list[list[float]]:
    """All 2^k vertices of [-1, 1]^k, or ``samples`` distinct ones drawn with the spec's seed."""
    count = 2**k
    if samples is None or samples >= count:
        if count > MAX_RUNS:
            raise SpecError(f"{k} generators: 2^{k} vertices are too many; give --samples", path="--plants")
        chosen = range(count)
    else:
        if k > 62:
            raise SpecError(f"{k} generators: too many to index vertices", path="--plants")
        rng = np.random.default_rng(np.random.SeedSequence([spec_seed, STREAM_VERTICES]))
        chosen = sorted(int(i) for i in rng.choice(count, size=samples, replace=False))
        notes.append(f"{samples} of the {count} vertices, drawn at random")
    return [[1.0 if (i >> j) & 1 else -1.0 for j in range(k)] for i in chosen]


def parse_sweep(text: str) -> list[str]:
    """``controller.kp=1,3,[10,20]`` → ``["controller.kp=1", "controller.kp=3", "controller.kp=[10,20]"]``.

    Values are split at commas outside brackets and braces; each is parsed
    as YAML later, by the override machinery.
    """
    key, sep, values = text.partition("=")
    if not sep or not key.strip() or not values.strip():
        raise SpecError(f"expected KEY.PATH=V1,V2,... (got {text!r})", path="--sweep")
    parts, depth, current = [], 0, ""
    for ch in values:
        depth += ch in "[{"
        depth -= ch in "]}"
        if ch == "," and depth == 0:
            parts.append(current)
            current = ""
        else:
            current += ch
    parts.append(current)
    if any(not p.strip() for p in parts):
        raise SpecError(f"an empty value in {text!r}", path="--sweep")
    return [f"{key.strip()}={p.strip()}" for p in parts]


def expand_sweeps(sweeps: Sequence[str]) -> list[tuple[str, ...]]:
    """The cartesian product of the sweeps: one tuple of overrides per setting."""
    axes = [parse_sweep(s) for s in sweeps]
    return [tuple(combo) for combo in itertools.product(*axes)] if axes else [()]


def campaign_directory(out_dir: Path, name: str) -> Path:
    """``<out_dir>/<name>-campaign-<UTC timestamp>`` (a fresh directory)."""
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    path, i = out_dir / f"{name}-campaign-{stamp}", 0
    while path.exists():
        i += 1
        path = out_dir / f"{name}-campaign-{stamp}-{i}"
    return path


def plan_campaign(loaded: LoadedSpec, directory: Path, samples: int | None = None,
                  plants: PlantMode = "random", sweeps: Sequence[str] = ()) -> CampaignPlan:
    """Every run of a campaign, validated, before anything runs.

    Parameters
    ----------
    loaded : LoadedSpec
        The spec (its ``--set`` overrides already applied).
    directory : Path
        The campaign directory (run files go to ``directory/runs``).
    samples : int, optional
        Number of true plants (see `draw_plants`); None: the spec's plant.
    plants : {"random", "vertices", "grid"}
        How plants are drawn.
    sweeps : sequence of str
        ``KEY.PATH=V1,V2,...`` each; settings are their cartesian product.
        In a spec with a ``controllers:`` list, ``controller.X`` applies to
        each controller that has parameter X (and to no other);
        ``controllers[i].X`` to controller i only.

    Raises
    ------
    SpecError
        Bad options, or a setting that makes the spec invalid.
    """
    if plants not in PLANT_MODES:
        raise SpecError(f"unknown plant mode {plants!r} (expected one of: {', '.join(PLANT_MODES)})",
                        path="--plants")
    spec = loaded.spec
    if spec.identification is not None:  # the runs of a campaign use a fixed set (robctl.pipeline identifies)
        raise loaded.locate(SpecError("a campaign does not run the identification: step; run the spec once "
                                      "with `robctl run`, then use the identified set "
                                      "(uncertainty: {from: FILE}) in the campaign", path="identification"))
    robot = load_robot(spec.robot, loaded.base_dir)
    uset = build_uncertainty(spec.uncertainty, robot, loaded.base_dir)
    draws, notes = draw_plants(samples, plants, len(uset.generator_names), spec.seed)
    settings = expand_sweeps(sweeps)
    _check_sweep_keys(sweeps, spec, "controllers" in loaded.data)
    if len(draws) * len(settings) * len(spec.controller_list) > MAX_RUNS:
        raise SpecError(f"more than {MAX_RUNS} runs", path="--samples")
    base = _pinned_base(loaded, uset.parameters.k, 0 if uset.motors is None else uset.motors.k)
    run_dir = Path(directory).resolve() / "runs"
    tasks: list[RunTask] = []
    seen: set[tuple[int, str]] = set()
    stems: set[str] = set()  # file names of distinct groups may slug alike
    for plant in draws:
        for setting in settings:
            for c in range(len(spec.controller_list)):
                data, applied = _task_data(base, spec, c, setting, plant)
                task_loaded = _validate(data, loaded, setting)
                name = task_loaded.spec.controller.display_name
                group = name + (f" ({', '.join(applied)})" if applied else "")
                if (plant.index, group) in seen:
                    continue  # this setting does not touch this controller: already planned
                seen.add((plant.index, group))
                if plant is draws[0]:
                    _check_constructs(task_loaded, loaded, c, setting)
                stem = f"p{plant.index:03d}-{_slug(group)}"
                path = run_dir / (f"{stem}.h5" if stem not in stems else f"{stem}-{len(tasks)}.h5")
                stems.add(stem)
                tasks.append(RunTask(len(tasks), plant.index, group, name, tuple(applied), data,
                                     loaded.filename, str(loaded.base_dir) if loaded.base_dir else None,
                                     str(path), _sha256(task_loaded.resolved_yaml), loaded.limits))
    options = {"samples": samples, "plants": plants, "sweep": list(sweeps)}
    return CampaignPlan(Path(directory).resolve(), spec.name, str(loaded.path or loaded.filename), options,
                        draws, settings, tasks, notes)


def _pinned_base(loaded: LoadedSpec, k: int, k_motors: int) -> dict[str, Any]:
    """Spec data with a ``random`` nominal model pinned to the draw the single run would make.

    ``k`` zonotope coefficients from the plant stream, then ``k_motors``
    motor-box coefficients from the motor stream (as `robctl.experiment`
    draws them).
    """
    data = copy.deepcopy(loaded.data)
    if loaded.spec.nominal == "random":
        seed = loaded.spec.seed
        delta = np.concatenate([rng_for(seed, STREAM_PLANT).uniform(-1.0, 1.0, k),
                                rng_for(seed, STREAM_MOTORS).uniform(-1.0, 1.0, k_motors)])
        data["nominal"] = {"delta": delta.tolist()}
    return data


def _task_data(base: dict[str, Any], spec: Any, c: int, setting: tuple[str, ...],
               plant: PlantDraw) -> tuple[dict[str, Any], list[str]]:
    """Single-controller spec data of controller ``c`` under ``setting`` on ``plant``."""
    data = copy.deepcopy(base)
    if plant.delta is not None:
        data["plant"] = {"delta": list(plant.delta)}
        data["seed"] = plant.seed
    listed = "controllers" in data
    overrides, applied = [], []
    for item in setting:
        key, _, value = item.partition("=")
        target = _override_target(key.strip(), listed, c, spec.controller_list[c].kind)
        if target is None:
            continue
        overrides.append(f"{target}={value}")
        applied.append(_short(target, value))
    try:
        data = apply_overrides(data, overrides, model=ExperimentSpec)
    except SpecError as err:  # say --sweep, not --set: the user typed a sweep
        raise SpecError(err.message, path="--sweep", errors=[f"--sweep {', '.join(setting)}: {err.message}"]) from None
    if listed:
        data["controller"] = data.pop("controllers")[c]
    return data, applied


def _override_target(key: str, listed: bool, c: int, kind: str) -> str | None:
    """Where a sweep key goes for controller ``c`` (None: it does not apply to it)."""
    if not listed:
        return key
    found = re.match(r"^controllers\[(\d+)\](\..+)?$", key)
    if found:
        return f"controllers[{c}]{found.group(2) or ''}" if int(found.group(1)) == c else None
    if key.startswith("controller."):
        rest = key[len("controller."):]
        field_name = re.split(r"[.\[]", rest, maxsplit=1)[0]
        if field_name not in REGISTRY[kind].Params.model_fields:
            return None
        return f"controllers[{c}].{rest}"
    return key


def _short(target: str, value: str) -> str:
    """A setting as shown in group labels: ``kp=3`` for controller keys, else ``key=value``."""
    rest = re.sub(r"^controllers?(\[\d+\])?\.", "", target)
    return f"{rest}={value}"


def _validate(data: dict[str, Any], loaded: LoadedSpec, setting: tuple[str, ...]) -> LoadedSpec:
    try:
        return spec_from_data(data, {}, loaded.filename, loaded.base_dir, None, loaded.path, loaded.limits)
    except SpecError as err:
        where = f"--sweep {', '.join(setting)}: " if setting else ""
        raise SpecError(err.message, path=err.path, errors=[where + line for line in err.errors]) from None


def _check_constructs(task_loaded: LoadedSpec, loaded: LoadedSpec, c: int, setting: tuple[str, ...]) -> None:
    """Construct the task's controller once (first plant), so a value only its constructor rejects is exit 2.

    Called once per (setting, controller): controllers with expensive offline
    constants are not built per plant. Only `SpecError` (bad input) stops the
    plan; any other exception is left to the run, which records it as failed.

    Raises
    ------
    SpecError
        Prefixed ``--sweep SETTING:``; without a setting, located in the
        original spec (its line, or ``(from --set)``).
    """
    from .experiment import build_experiment

    try:
        build_experiment(task_loaded).make_controller(0)
    except SpecError as err:
        if setting:
            raise SpecError(err.message, path=err.path,
                            errors=[f"--sweep {', '.join(setting)}: {line}" for line in err.errors]) from None
        path = err.path
        if path and "controllers" in loaded.data and path.startswith("controller"):
            path = re.sub(r"^controller\b", f"controllers[{c}]", path)
        raise loaded.locate(SpecError(err.message, path=path)) from None
    except Exception:  # not bad input: the run records it as failed
        return


def _check_sweep_keys(sweeps: Sequence[str], spec: Any, listed: bool) -> None:
    """In a ``controllers:`` spec, a sweep key that reaches no controller is an error, not a no-op."""
    if not listed:
        return  # validation of the resulting specs rejects unknown keys
    kinds = [c.kind for c in spec.controller_list]
    for sweep in sweeps:
        key = sweep.partition("=")[0].strip()
        found = re.match(r"^controllers\[(\d+)\]", key)
        if found and int(found.group(1)) >= len(kinds):
            raise SpecError(f"'{key}': the spec has {len(kinds)} controllers", path="--sweep")
        if key.startswith("controller."):
            name = re.split(r"[.\[]", key[len("controller."):], maxsplit=1)[0]
            fields = sorted({f for k in kinds for f in REGISTRY[k].Params.model_fields})
            if name not in fields:
                raise SpecError(f"no controller of the spec has parameter '{name}'" + did_you_mean(name, fields),
                                path="--sweep")


# -- executing ---------------------------------------------------------------------

def execute_task(task: RunTask) -> dict[str, Any]:
    """Run one campaign task (in-process or on a Dask worker); never raises for a failed run.

    Returns
    -------
    dict
        The run's record: identity, ``status`` (``ok`` / ``diverged`` /
        ``interrupted`` / ``error``), ``error`` text, ``wall_time_s``,
        ``cpu_time_s`` (of the executing process, its other threads
        included) and the summary metrics (plain floats and lists).
    """
    from .runner import run_loaded

    start, cpu = _time.perf_counter(), _time.process_time()
    record = _record_head(task)
    try:
        loaded = spec_from_data(task.data, {}, task.filename, Path(task.base_dir) if task.base_dir else None,
                                limits=task.limits)
        (result,) = run_loaded(loaded, out_paths=[Path(task.path)])
    except Exception as err:  # recorded, the campaign goes on
        message = "; ".join(err.errors) if isinstance(err, SpecError) else str(err)
        record.update(status="error", error=f"{type(err).__name__}: {message}")
    else:
        record.update(status=result.status, file=str(result.path), reason=result.reason,
                      metrics=_metrics(result.summary))
    record.update(wall_time_s=_time.perf_counter() - start, cpu_time_s=_time.process_time() - cpu)
    return record


def _record_head(task: RunTask) -> dict[str, Any]:
    return {"index": task.index, "plant": task.plant, "group": task.group, "controller": task.controller,
            "overrides": list(task.overrides), "file": task.path, "spec_sha256": task.spec_sha256,
            "status": "pending", "error": "", "reason": "", "resumed": False, "wall_time_s": None,
            "cpu_time_s": None, "metrics": {}}


def _metrics(summary: dict[str, Any]) -> dict[str, Any]:
    return {k: plain_value(v) for k, v in summary.items()
            if k not in ("status", "controller") and not k.startswith("const.")}


def finished_record(task: RunTask) -> dict[str, Any] | None:
    """The record of ``task`` from its run file, if that file is a finished run of this very task."""
    path = Path(task.path)
    if not path.exists():
        return None
    try:
        run = read_run(path)
    except (FileNotFoundError, OSError):
        return None
    attrs = run.attrs
    if attrs.get("spec_sha256") != task.spec_sha256 or attrs.get("status") not in FINISHED:
        return None
    if "summary" not in run.groups or (attrs.get("status") == "ok" and not attrs.get("complete")):
        return None
    record = _record_head(task)
    record.update(status=attrs["status"], reason=str(attrs.get("reason", "")), resumed=True,
                  wall_time_s=attrs.get("wall_time_s"), metrics=_metrics(run.summary))
    return record


def set_aside(paths: Iterable[Path], directory: Path) -> list[Path]:
    """Move stale run files (and ``.partial`` leftovers) to ``directory/stale`` (nothing is deleted)."""
    moved = []
    for path in paths:
        if not path.exists():
            continue
        stale = directory / "stale"
        stale.mkdir(exist_ok=True)
        target, i = stale / path.name, 0
        while target.exists():
            i += 1
            target = stale / f"{path.name}.{i}"
        shutil.move(str(path), target)
        moved.append(target)
    return moved


Progress = Callable[[int, int, dict[str, Any]], None]


def run_campaign(plan: CampaignPlan, workers: int = 1, scheduler: str | None = None,
                 resume: bool = False, progress: Progress | None = None) -> CampaignResult:
    """Execute a planned campaign and write ``campaign.json``.

    Parameters
    ----------
    plan : CampaignPlan
        From `plan_campaign`.
    workers : int
        1: in-process; more: a dask.distributed `LocalCluster` with this many
        single-threaded worker processes (ignored with ``scheduler``).
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:port``); its
        workers must see the campaign directory and the spec's files.
    resume : bool
        Skip tasks whose run file is a finished run of the same spec
        (`finished_record`); move other existing files aside.
    progress : callable, optional
        ``progress(done, total, record)`` after each run (and once for the
        skipped runs).

    Returns
    -------
    CampaignResult
        On Ctrl-C, the runs completed so far with ``interrupted = True``.
    """
    if workers < 1:
        raise SpecError("must be at least 1", path="--workers")
    (plan.directory / "runs").mkdir(parents=True, exist_ok=True)
    records: list[dict[str, Any]] = [_record_head(t) for t in plan.tasks]
    todo = _resumable(plan, records) if resume else list(plan.tasks)
    if not resume:
        clash = [t.path for t in plan.tasks if Path(t.path).exists()]
        if clash:
            raise SpecError(f"{plan.directory} already holds runs ({Path(clash[0]).name}…): "
                            "use --resume to continue it", path="--resume")
    skipped = len(plan.tasks) - len(todo)
    saver = _Saver(plan, records)
    saver.save(force=True)
    done = skipped
    if progress is not None:
        progress(done, len(plan.tasks), {})
    interrupted = False
    try:
        with contextlib.closing(_execute(todo, workers, scheduler)) as stream:
            for record in stream:
                records[record["index"]] = record
                done += 1
                if progress is not None:
                    progress(done, len(plan.tasks), record)
                saver.save()
                if record["status"] == "interrupted":
                    raise KeyboardInterrupt
    except KeyboardInterrupt:
        interrupted = True
    result = CampaignResult(plan, records, aggregate(records), done - skipped, skipped, interrupted)
    saver.save(force=True, aggregate_rows=result.aggregate)
    return result


def _resumable(plan: CampaignPlan, records: list[dict[str, Any]]) -> list[RunTask]:
    """Fill the records of finished tasks; set aside stale files and partial leftovers; return the tasks to run."""
    todo = []
    stale = sorted((plan.directory / "runs").glob("*.partial"))
    for task in plan.tasks:
        record = finished_record(task)
        if record is not None:
            records[task.index] = record
        else:
            todo.append(task)
            stale.append(Path(task.path))
    set_aside(stale, plan.directory)
    return todo


def _execute(tasks: list[RunTask], workers: int, scheduler: str | None) -> Iterable[dict[str, Any]]:
    """Records of ``tasks`` as they complete."""
    if not tasks:
        return
    if scheduler is None and workers == 1:
        for task in tasks:
            yield execute_task(task)
        return
    yield from _execute_dask(tasks, min(workers, len(tasks)), scheduler)


def _execute_dask(tasks: list[RunTask], workers: int, scheduler: str | None) -> Iterable[dict[str, Any]]:
    import logging

    import dask
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        # no dashboard, so no use for the workers' statistical profiler (it samples the run's stack every 10 ms)
        with dask.config.set({"distributed.worker.profile.enabled": False}):
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                   dashboard_address=None, silence_logs=logging.ERROR)
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler)  # timeout: Dask's distributed.comm.timeouts.connect
        except (OSError, ValueError) as err:  # unreachable (TimeoutError is an OSError) or a bad address
            raise SpecError(f"cannot reach the Dask scheduler at {scheduler}: {err}", path="--scheduler") from None
    try:
        futures = {client.submit(execute_task, task, pure=False): task for task in tasks}
        for future in as_completed(futures):
            task = futures.pop(future)
            try:
                yield future.result()
            except Exception as err:  # the worker died or the task could not run: record it
                record = _record_head(task)
                record.update(status="error", error=f"{type(err).__name__}: {err}")
                yield record
        futures.clear()
    finally:
        for future in list(futures):
            future.cancel()
        client.close()
        if cluster is not None:
            cluster.close()


class _Saver:
    """Writes ``campaign.json`` atomically, at most every `SAVE_EVERY_S` unless forced."""

    def __init__(self, plan: CampaignPlan, records: list[dict[str, Any]]) -> None:
        self.plan, self.records, self.last = plan, records, -math.inf

    def save(self, force: bool = False, aggregate_rows: list[dict[str, Any]] | None = None) -> None:
        now = _time.monotonic()
        if not force and now - self.last < SAVE_EVERY_S:
            return
        self.last = now
        write_campaign(self.plan, self.records, aggregate_rows if aggregate_rows is not None
                       else aggregate(self.records))


def write_campaign(plan: CampaignPlan, records: list[dict[str, Any]], aggregate_rows: list[dict[str, Any]]) -> Path:
    """Write ``campaign.json``: plan, per-run table, aggregate statistics."""
    data = {
        "robctl_version": __version__,
        "spec_name": plan.spec_name,
        "spec_file": plan.spec_file,
        "updated": _dt.datetime.now(_dt.timezone.utc).isoformat(),
        "options": plan.options,
        "notes": plan.notes,
        "plants": [asdict(p) for p in plan.plants],
        "settings": [list(s) for s in plan.settings],
        "runs": records,
        "aggregate": aggregate_rows,
    }
    path = plan.directory / CAMPAIGN_FILE
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=1, allow_nan=False))
    os.replace(tmp, path)
    return path


def read_campaign(directory: Path) -> dict[str, Any]:
    """``campaign.json`` of a campaign directory (or the file itself)."""
    path = Path(directory)
    path = path / CAMPAIGN_FILE if path.is_dir() else path
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise SpecError(f"{path}: no campaign here (campaign.json missing)") from None
    except json.JSONDecodeError as err:
        raise SpecError(f"{path}: not a campaign file ({err})") from None


def flat_rows(records: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Records with their metrics flattened in (for plots and tables)."""
    return [{**{k: v for k, v in r.items() if k != "metrics"}, **r.get("metrics", {})} for r in records]


# -- statistics ----------------------------------------------------------------------

def aggregate(records: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Statistics per group (controller and setting) over the campaign's plants.

    For each metric of `AGGREGATE_METRICS`, over the runs that completed
    (status ``ok``): the median, the 95th percentile on the bad side (5th
    for a metric where higher is better) and the worst value. Counts: runs,
    ``ok``, ``diverged``, ``failed`` (error or interrupted), ``pending``,
    ``guaranteed``: completed runs that check a guarantee, and ``violated``:
    completed runs that broke one — a guaranteed (not ``sampling``) bound
    that was not sound on every sample (``bound_soundness < 1``), or an
    observed ultimate bound above the theoretical one
    (``ultimate_within_bound`` false).
    """
    groups: dict[str, list[dict[str, Any]]] = {}
    for r in records:
        groups.setdefault(r["group"], []).append(r)
    rows = []
    for group, members in groups.items():
        ok = [r for r in members if r["status"] == "ok"]
        row: dict[str, Any] = {
            "group": group, "controller": members[0]["controller"], "runs": len(members), "ok": len(ok),
            "diverged": sum(r["status"] == "diverged" for r in members),
            "failed": sum(r["status"] in ("error", "interrupted") for r in members),
            "pending": sum(r["status"] == "pending" for r in members),
            "guaranteed": sum(_has_guarantee(r) for r in ok),
            "violated": sum(_violated(r) for r in ok),
            "stats": {},
        }
        for key in AGGREGATE_METRICS:
            values = np.array([scalar_score(r["metrics"].get(key)) for r in ok], dtype=float)
            values = values[np.isfinite(values)]
            if values.size:
                row["stats"][key] = _stats(values, _lower_is_better(key))
        rows.append(row)
    return rows


def _has_guarantee(record: dict[str, Any]) -> bool:
    """The run checks a guaranteed (not sampled) bound or a theoretical ultimate bound."""
    metrics = record["metrics"]
    guaranteed_bound = metrics.get("bound_guaranteed") is not False and "bound_soundness" in metrics
    return guaranteed_bound or "ultimate_within_bound" in metrics


def _violated(record: dict[str, Any]) -> bool:
    """A guaranteed bound was unsound on some sample, or the theoretical ultimate bound was exceeded."""
    metrics = record["metrics"]
    soundness = metrics.get("bound_soundness")
    unsound = metrics.get("bound_guaranteed") is not False and soundness is not None and soundness < 1.0
    return unsound or metrics.get("ultimate_within_bound") is False


def _lower_is_better(key: str) -> bool:
    info = METRIC_INFO.get(key)
    return info.lower_is_better if info else key != "bound_soundness"


def _stats(values: np.ndarray, lower_is_better: bool) -> dict[str, float]:
    return {"median": float(np.median(values)),
            "p95": float(np.percentile(values, 95 if lower_is_better else 5)),
            "worst": float(values.max() if lower_is_better else values.min()),
            "n": int(values.size)}


def best_groups(rows: Sequence[dict[str, Any]], key: str, stat: str) -> int | None:
    """Index of the group with the best ``stat`` of metric ``key`` (None if no contest)."""
    values = [r["stats"].get(key, {}).get(stat) for r in rows]
    return best_index(values, _lower_is_better(key))


def deterministic_metrics(metrics: dict[str, Any]) -> dict[str, Any]:
    """A run's metrics without the timing ones (`TIMING_METRICS`), for reproducibility checks."""
    return {k: v for k, v in metrics.items() if k not in TIMING_METRICS}


def _sha256(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.=+-]+", "_", name).strip("_")[:120]


__all__ = ["CampaignPlan", "CampaignResult", "PlantDraw", "RunTask", "aggregate", "deterministic_metrics",
           "draw_plants", "execute_task", "expand_sweeps", "finished_record", "plan_campaign", "parse_sweep",
           "read_campaign", "run_campaign", "write_campaign"]
