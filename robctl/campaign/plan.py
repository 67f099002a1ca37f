"""Campaign planning: true plants × parameter settings × controllers → self-contained run tasks.

`plan_campaign` draws the true plants from the spec's uncertainty set
(`draw_plants`), expands ``--sweep`` settings (cartesian product,
`expand_sweeps`) and writes every (plant, setting, controller) as a
single-controller spec (`RunTask.data`): the plant as ``plant: {delta:
[...]}``, the plant's own ``seed`` (sensor noise, disturbance) and one
``controller:``. Every task is validated, and each (setting, controller) is
constructed once on the first plant, before anything runs. Sweep keys and
error paths are handled as key tuples (`robctl.spec.path_to_loc`,
`robctl.specio.format_path`), never by rewriting text.

Seeds: plant index i has its own `numpy.random.SeedSequence` ``[spec seed,
4, i]``, spawned into one stream for the plant draw and one for the run
seed, so the random streams are the same whichever worker runs a task and
whatever the number of workers. All controllers and settings on one plant
share the plant and its noise realisation.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from ..controllers import controller_class
from ..errors import SpecError
from ..experiment import STREAM_NOMINAL, STREAM_NOMINAL_MOTORS, build_experiment, rng_for
from ..limits import RunLimits, check_campaign_size
from ..paths import safe_filename
from ..robots import load_robot
from ..spec import ExperimentSpec, LoadedSpec, path_to_loc, spec_from_data
from ..specio import apply_overrides, did_you_mean, format_path
from ..uncertainty import build_uncertainty

STREAM_CAMPAIGN = 4
"""SeedSequence key of the campaign's plant draws (after the experiment's four streams)."""
STREAM_VERTICES = 5
"""SeedSequence key of the choice of vertices when fewer than all are asked for."""

PlantMode = Literal["random", "vertices", "grid"]
PLANT_MODES = ("random", "vertices", "grid")
MAX_RUNS = 100_000

SECONDS_PER_JOINT_STEP = 1.2e-5
"""Estimated wall time of one integration step per joint (planar2 and ur5 on one core), s.

Only used to batch short runs into Dask tasks (`RunTask.cost_s`); a wrong
estimate changes batching, never results.
"""
DEFAULT_COST_S = 1.0
"""Estimated cost of a run whose experiment could not be built at plan time, s."""

SHARED_SECTIONS = ("robot", "uncertainty", "trajectory", "sensors", "simulation")
"""Spec sections that determine `robctl.experiment.SharedParts` (robot, set, reference)."""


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
    """One run of a campaign: a complete single-controller spec and the file it owns.

    Everything a worker needs travels in the task as plain data (spec data,
    seeds, paths; no class objects), so it pickles to any worker, plugin
    controllers included. ``shared_key`` is the hash of the spec sections
    that workers cache built experiments by (`SHARED_SECTIONS`); ``cost_s``
    an estimate of the run's wall time, s, for batching; ``limits`` the run
    size caps (``--max-memory``, ``--max-steps``).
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
    shared_key: str = ""
    cost_s: float = DEFAULT_COST_S
    limits: RunLimits = RunLimits()


@dataclass
class CampaignPlan:
    """The runs of a campaign and where they go.

    ``identity`` says what shapes the plan (`campaign_identity`): a resume
    must match it.
    """

    directory: Path
    spec_name: str
    spec_file: str
    options: dict[str, Any]
    plants: list[PlantDraw]
    settings: list[tuple[str, ...]]
    tasks: list[RunTask]
    notes: list[str] = field(default_factory=list)
    identity: dict[str, Any] = field(default_factory=dict)
    spec_data: dict[str, Any] = field(default_factory=dict)


# -- plants ------------------------------------------------------------------------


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
    if samples is not None and samples > MAX_RUNS:  # before a single draw is made
        raise SpecError(f"{samples} plants: more than the {MAX_RUNS} runs a campaign may have", path="--samples")
    if samples is None and mode == "random":
        return [PlantDraw(0, None, spec_seed, "spec")], notes
    if k == 0:
        raise SpecError("the uncertainty set has no generators: every plant would be the same", path="uncertainty")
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


# -- sweeps ------------------------------------------------------------------------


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


def _sweep_loc(item: str) -> tuple[str | int, ...]:
    """The key of a sweep item ``KEY.PATH=VALUE`` as a key tuple."""
    return path_to_loc(item.partition("=")[0].strip())


def _override_target(loc: tuple[str | int, ...], listed: bool, c: int, kind: str) -> tuple[str | int, ...] | None:
    """Where a sweep key goes for controller ``c`` of the spec (None: it does not apply to it).

    In a ``controllers:`` spec, ``controllers[i].X`` reaches controller i
    only, and ``controller.X`` each controller whose parameters have X.
    """
    if not listed or not loc:
        return loc
    if loc[0] == "controllers" and len(loc) > 1 and isinstance(loc[1], int):
        return loc if loc[1] == c else None
    if loc[0] == "controller" and len(loc) > 1:
        if loc[1] not in controller_class(kind).Params.model_fields:
            return None
        return ("controllers", c, *loc[1:])
    return loc


def _short(target: tuple[str | int, ...], value: str) -> str:
    """A setting as shown in group labels: ``kp=3`` for controller keys, else ``key=value``."""
    rest = target
    if rest[:1] == ("controller",):
        rest = rest[1:]
    elif rest[:1] == ("controllers",) and len(rest) > 1 and isinstance(rest[1], int):
        rest = rest[2:]
    return f"{format_path(rest)}={value}"


def _check_sweep_keys(sweeps: Sequence[str], spec: Any, listed: bool) -> None:
    """In a ``controllers:`` spec, a sweep key that reaches no controller is an error, not a no-op."""
    if not listed:
        return  # validation of the resulting specs rejects unknown keys
    kinds = [c.kind for c in spec.controller_list]
    for sweep in sweeps:
        loc = _sweep_loc(sweep)
        key = format_path(loc)
        if loc[:1] == ("controllers",) and len(loc) > 1 and isinstance(loc[1], int) and loc[1] >= len(kinds):
            raise SpecError(f"'{key}': the spec has {len(kinds)} controllers", path="--sweep")
        if loc[:1] == ("controller",) and len(loc) > 1:
            name = str(loc[1])
            fields = sorted({f for k in kinds for f in controller_class(k).Params.model_fields})
            if name not in fields:
                raise SpecError(
                    f"no controller of the spec has parameter '{name}'" + did_you_mean(name, fields), path="--sweep"
                )


# -- the plan ----------------------------------------------------------------------


def plan_campaign(
    loaded: LoadedSpec,
    directory: Path,
    samples: int | None = None,
    plants: PlantMode = "random",
    sweeps: Sequence[str] = (),
) -> CampaignPlan:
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
        raise SpecError(f"unknown plant mode {plants!r} (expected one of: {', '.join(PLANT_MODES)})", path="--plants")
    spec = loaded.spec
    check_campaign_size(samples, [len(parse_sweep(s)) for s in sweeps], len(spec.controller_list), MAX_RUNS)
    if spec.identification is not None:  # the runs of a campaign use a fixed set (robctl.pipeline identifies)
        raise loaded.locate(
            SpecError(
                "a campaign does not run the identification: step; run the spec once "
                "with `robctl run`, then use the identified set "
                "(uncertainty: {from: FILE}) in the campaign",
                path="identification",
            )
        )
    robot = load_robot(spec.robot, loaded.base_dir)
    uset = build_uncertainty(spec.uncertainty, robot, loaded.base_dir)
    draws, notes = draw_plants(samples, plants, len(uset.generator_names), spec.seed)
    settings = expand_sweeps(sweeps)
    listed = "controllers" in loaded.data
    _check_sweep_keys(sweeps, spec, listed)
    if len(draws) * len(settings) * len(spec.controller_list) > MAX_RUNS:
        raise SpecError(f"more than {MAX_RUNS} runs", path="--samples")
    base = _pinned_base(loaded, uset.parameters.k, 0 if uset.motors is None else uset.motors.k)
    run_dir = Path(directory).resolve() / "runs"
    tasks: list[RunTask] = []
    seen: set[tuple[int, str]] = set()
    stems: set[str] = set()  # file names of distinct groups may slug alike
    costs: dict[str, float] = {}
    for plant in draws:
        for setting in settings:
            for c in range(len(spec.controller_list)):
                data, applied = _task_data(base, spec, c, setting, plant, listed)
                task_loaded = _validate(data, loaded, setting)
                name = task_loaded.spec.controller.display_name
                group = name + (f" ({', '.join(applied)})" if applied else "")
                if (plant.index, group) in seen:
                    continue  # this setting does not touch this controller: already planned
                seen.add((plant.index, group))
                if group not in costs:  # the first plant: construct once per (setting, controller)
                    costs[group] = _check_constructs(task_loaded, loaded, c, setting, listed)
                stem = f"p{plant.index:03d}-{safe_filename(group)}"
                path = run_dir / (f"{stem}.h5" if stem not in stems else f"{stem}-{len(tasks)}.h5")
                stems.add(stem)
                tasks.append(
                    RunTask(
                        len(tasks),
                        plant.index,
                        group,
                        name,
                        tuple(applied),
                        data,
                        loaded.filename,
                        str(loaded.base_dir) if loaded.base_dir else None,
                        str(path),
                        sha256_text(task_loaded.resolved_yaml),
                        shared_key(data),
                        costs[group],
                        loaded.limits,
                    )
                )
    options = {"samples": samples, "plants": plants, "sweep": list(sweeps)}
    return CampaignPlan(
        Path(directory).resolve(),
        spec.name,
        str(loaded.path or loaded.filename),
        options,
        draws,
        settings,
        tasks,
        notes,
        campaign_identity(loaded, options),
        loaded.data,
    )


def campaign_identity(loaded: LoadedSpec, options: dict[str, Any]) -> dict[str, Any]:
    """What shapes a campaign's plan: the resolved spec's hash and the plan options.

    A resume must match it (`robctl.campaign.store.check_resume`); the
    number of workers and the scheduler do not shape the plan.
    """
    return {
        "spec_sha256": sha256_text(loaded.resolved_yaml),
        "samples": options["samples"],
        "plants": options["plants"],
        "sweep": list(options["sweep"]),
    }


def shared_key(data: dict[str, Any]) -> str:
    """Hash of the spec sections a built `robctl.experiment.SharedParts` depends on."""
    return sha256_text(json.dumps({k: data.get(k) for k in SHARED_SECTIONS}, sort_keys=True, default=str))


def sha256_text(text: str) -> str:
    """SHA-256 hex digest of a text (UTF-8)."""
    return hashlib.sha256(text.encode()).hexdigest()


def _pinned_base(loaded: LoadedSpec, k: int, k_motors: int) -> dict[str, Any]:
    """Spec data with a ``random`` nominal model pinned to the draw the single run would make.

    ``k`` zonotope coefficients from the nominal stream, then ``k_motors``
    motor-box coefficients from the nominal motor stream (as `robctl.experiment`
    draws them).
    """
    data = copy.deepcopy(loaded.data)
    if loaded.spec.nominal == "random":
        seed = loaded.spec.seed
        delta = np.concatenate(
            [
                rng_for(seed, STREAM_NOMINAL).uniform(-1.0, 1.0, k),
                rng_for(seed, STREAM_NOMINAL_MOTORS).uniform(-1.0, 1.0, k_motors),
            ]
        )
        data["nominal"] = {"delta": delta.tolist()}
    return data


def _task_data(
    base: dict[str, Any], spec: Any, c: int, setting: tuple[str, ...], plant: PlantDraw, listed: bool
) -> tuple[dict[str, Any], list[str]]:
    """Single-controller spec data of controller ``c`` under ``setting`` on ``plant``."""
    data = copy.deepcopy(base)
    if plant.delta is not None:
        data["plant"] = {"delta": list(plant.delta)}
        data["seed"] = plant.seed
    overrides, applied = [], []
    for item in setting:
        value = item.partition("=")[2]
        target = _override_target(_sweep_loc(item), listed, c, spec.controller_list[c].kind)
        if target is None:
            continue
        overrides.append(f"{format_path(target)}={value}")
        applied.append(_short(target, value))
    try:
        data = apply_overrides(data, overrides, model=ExperimentSpec)
    except SpecError as err:  # say --sweep, not --set: the user typed a sweep
        raise SpecError(err.message, path="--sweep", errors=[f"--sweep {', '.join(setting)}: {err.message}"]) from None
    if listed:
        data["controller"] = data.pop("controllers")[c]
    return data, applied


def _validate(data: dict[str, Any], loaded: LoadedSpec, setting: tuple[str, ...]) -> LoadedSpec:
    try:
        return spec_from_data(data, {}, loaded.filename, loaded.base_dir, None, loaded.path, loaded.limits)
    except SpecError as err:
        where = f"--sweep {', '.join(setting)}: " if setting else ""
        raise SpecError(err.message, path=err.path, errors=[where + line for line in err.errors]) from None


def _check_constructs(
    task_loaded: LoadedSpec, loaded: LoadedSpec, c: int, setting: tuple[str, ...], listed: bool
) -> float:
    """Construct the task's controller once (first plant), so a value only its constructor rejects is exit 2.

    Called once per (setting, controller): controllers with expensive offline
    constants are not built per plant. Only `SpecError` (bad input) stops the
    plan; any other exception is left to the run, which records it as failed.

    Returns
    -------
    float
        The run's estimated wall time, s (`SECONDS_PER_JOINT_STEP`).

    Raises
    ------
    SpecError
        Prefixed ``--sweep SETTING:``; without a setting, located in the
        original spec (its line, or ``(from --set)``).
    """
    try:
        exp = build_experiment(task_loaded)
        exp.make_controller(0)
    except SpecError as err:
        if setting:
            raise SpecError(
                err.message, path=err.path, errors=[f"--sweep {', '.join(setting)}: {line}" for line in err.errors]
            ) from None
        loc = path_to_loc(err.path) if err.path else ()
        if listed and loc[:1] == ("controller",):  # the task's controller is controllers[c] of the spec
            loc = ("controllers", c, *loc[1:])
        raise loaded.locate(SpecError(err.message, path=format_path(loc) or None)) from None
    except Exception:  # not bad input: the run records it as failed
        return DEFAULT_COST_S
    return exp.n_samples * exp.substeps * exp.robot.n * SECONDS_PER_JOINT_STEP
