"""Run a spec: the ``identification:`` step (collect data, fit the set), then the controllers.

Source of the identification step: seeds/001_061f90cfaac33ab3.txt (Giusti,
Liu, Althoff), §III-C and §IV: an arbitrary controller tracks an excitation
trajectory on the true robot, the tightest reachset-conformant set is fitted
to the measured positions and torques (`robctl.identify`), and the
controllers then run with the identified set.

This module sits above the runner: `run_spec` builds the experiment, runs
the identification step when the spec has one (each data-collection run is
built with `robctl.experiment.build_experiment` and run with
`robctl.runner.run_controller`), then runs every controller with
`robctl.runner.run_experiment`. The runner knows nothing of identification.
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from .errors import SpecError
from .experiment import STREAM_NOMINAL, Experiment, build_experiment, rng_for
from .identify import (
    FitOptions,
    Structure,
    box_structure,
    identify_files,
    structure_from_set,
    structure_from_spec,
    write_uncertainty_yaml,
)
from .robots import Dynamics, Robot
from .runlog import unique_path
from .runner import Progress, RunResult, default_output_path, run_controller, run_experiment
from .spec import InitialSpec, LoadedSpec, path_to_loc
from .status import RunStatus
from .uncertainty import UncertaintySet, choose_parameters
from .yamlio import dump_yaml, format_path


@dataclass(frozen=True)
class IdentificationOutcome:
    """What the spec's ``identification:`` step did, for the CLI to print.

    Attributes
    ----------
    train_files : tuple of Path
        Run files of the data-collection runs whose data were fitted, in
        plant order (``<name>-identify-train<i>-<stamp>.h5``).
    validation_files : tuple of Path
        Run files of the held-out plants (only checked, not fitted); empty
        without ``validation_plants``.
    training_containment : float
        Fraction (0…1) of training (sample, joint) pairs inside the identified
        set's predicted torque interval, computed on the set itself
        (`robctl.identify.containment`); NaN counts as outside.
    validation_containment : float or None
        The same on the held-out data; None without validation plants.
    report : dict
        The JSON-ready report of `robctl.identify.identify`: ``robot``,
        ``samples``, ``structure``, ``norm``, ``objective``, ``solver``,
        ``generators`` (identified vs prior intervals), ``disturbance``,
        ``training`` / ``validation`` (containment dicts), ``mean_width``
        (N·m per joint), ``test_end``, ``warnings``.
    set_path : Path
        The identified set, written as an uncertainty YAML
        (``<name>-identified-<stamp>.yaml``, usable as ``uncertainty: {from: …}``).
    """

    train_files: tuple[Path, ...]
    validation_files: tuple[Path, ...]
    training_containment: float
    validation_containment: float | None
    report: dict[str, Any]
    set_path: Path


@dataclass(frozen=True)
class SpecResult:
    """What `run_spec` returns: one `RunResult` per controller, and the identification step's outcome."""

    runs: list[RunResult]
    identification: IdentificationOutcome | None = None


def run_spec(loaded: LoadedSpec, out_dir: Path = Path("runs"), progress: Progress | None = None) -> SpecResult:
    """Run a loaded spec: its identification step if it has one, then every controller.

    Parameters
    ----------
    loaded : LoadedSpec
        The spec (overrides applied).
    out_dir : Path
        Directory of the run files, the collection runs and the identified set.
    progress : callable, optional
        ``progress(label, done, total)`` per run (collection runs included).

    Raises
    ------
    SpecError
        Bad input, located in the spec (an identification error names its
        ``identification.…`` key and line).
    """
    out_dir = Path(out_dir)
    exp = build_experiment(loaded)
    outcome = None
    if exp.spec.identification is not None:
        exp, outcome = identification_step(exp, out_dir, progress)
    return SpecResult(run_experiment(exp, out_dir, progress=progress), outcome)


def identification_step(
    exp: Experiment, out_dir: Path, progress: Progress | None = None
) -> tuple[Experiment, IdentificationOutcome]:
    """The ``identification:`` step of a spec: collect, fit, and hand back the experiment to run.

    Data are collected on each plant of the plan (`collect_data`, one run
    file each, in ``out_dir``), the bounds fitted (`robctl.identify.identify`),
    the set written to ``<out_dir>/<name>-identified-<stamp>.yaml``, and the
    experiment returned with the identified set as its uncertainty and
    ``nominal:`` re-chosen from it. The true plant is untouched.
    """
    loaded, ident = exp.loaded, exp.spec.identification
    structure = _plan_structure(exp, ident.fit)
    train = collect_data(exp, ident.plants, "train", out_dir, progress)
    held = (
        collect_data(exp, ident.validation_plants, "validation", out_dir, progress) if ident.validation_plants else []
    )
    try:
        result = identify_files(train, exp.robot, structure, ident.fit, held or None)
    except SpecError as err:
        raise loaded.locate(SpecError(err.message, path=_fit_path(err.path))) from None
    uset = result.uset
    uset.provenance["report"] = {
        key: result.report[key]
        for key in ("training", "validation", "mean_width", "disturbance", "warnings", "test_end", "generators")
    }
    set_path = _write_set(uset, exp.robot, out_dir, exp.spec.name)
    try:
        nominal = choose_parameters(
            exp.spec.nominal, uset, exp.robot, rng_for(exp.spec.seed, STREAM_NOMINAL), exp.plant.theta, "nominal"
        )
    except SpecError as err:
        raise loaded.locate(err) from None
    validation = result.report.get("validation")
    outcome = IdentificationOutcome(
        tuple(train),
        tuple(held),
        result.report["training"]["contained_fraction"],
        validation["contained_fraction"] if validation else None,
        result.report,
        set_path,
    )
    return replace(
        exp,
        uncertainty=uset,
        nominal=Dynamics(exp.robot, nominal),
        plant_in_set=bool(uset.parameters.contains(exp.plant.theta)),
    ), outcome


def _fit_path(path: str | None) -> str:
    return "identification.fit" + (f".{path}" if path else "")


def _plan_structure(exp: Experiment, fit: FitOptions) -> Structure:
    if fit.structure == "box":
        return box_structure(exp.robot)
    if fit.structure == "uncertainty":
        spec = exp.spec.uncertainty
        bounded = spec is not None and (spec.disturbance is not None or spec.from_file is not None)
        return structure_from_set(exp.uncertainty, bounded, "the spec's uncertainty set")
    try:
        return structure_from_spec(fit.structure, exp.robot, exp.loaded.base_dir, "identification.fit.structure")
    except SpecError as err:
        raise exp.loaded.locate(
            SpecError(
                err.message,
                path=f"identification.fit.structure.{err.path}" if err.path else "identification.fit.structure",
            )
        ) from None


def collect_data(
    exp: Experiment, plants: list[Any] | int | None, role: str, out_dir: Path, progress: Progress | None = None
) -> list[Path]:
    """Run the driving controller on the excitation for each plant; the run files' paths.

    Each plant gets its own spec (`collection_spec`: the original with
    ``trajectory`` = the excitation repeated ``repeats`` times,
    ``controller`` = the driving controller, ``plant`` = the variation, a
    seed derived from the spec's seed, plant index and role, ``sensors`` of
    the plan), derived from the validated spec, so that every run file
    records exactly how its data were made (its ``spec_yaml``: the
    collection spec dumped from the model). Each is built and run directly
    (`build_experiment`, `run_controller`); an error names the
    ``identification.…`` key it comes from, with its YAML line.
    """
    loaded, spec = exp.loaded, exp.spec
    choices = _plant_choices(plants, spec.plant)
    paths = []
    for i, choice in enumerate(choices):
        where = f"identification ({role} plant {i + 1}/{len(choices)})"
        label = f"identify-{role}{i + 1}"
        cb = (lambda k, total, _w=label: progress(_w, k, total)) if progress else None
        sections = _collection_sections(spec.identification, plants, role, i)
        try:
            sub = collection_spec(loaded, choice, _collection_seed(spec.seed, role, i), f"{loaded.filename}: {where}")
            sub_exp = build_experiment(sub)
            result = run_controller(
                sub_exp, sub_exp.make_controller(0), default_output_path(out_dir, spec.name, label), cb
            )
        except SpecError as err:
            raise loaded.locate(SpecError(f"{where}: {err.message}", path=_source_path(err.path, sections))) from None
        if result.status != RunStatus.OK:
            raise loaded.locate(
                SpecError(
                    f"data collection on {role} plant {i + 1} ended {result.status}"
                    f"{': ' + result.reason if result.reason else ''} (driving controller too weak, or excitation "
                    "too aggressive?)",
                    path="identification.controller",
                )
            )
        paths.append(result.path)
    return paths


def collection_spec(loaded: LoadedSpec, plant: Any, seed: int, filename: str) -> LoadedSpec:
    """The spec of one data-collection run, derived from the validated spec with ``model_copy``.

    Parameters
    ----------
    loaded : LoadedSpec
        The spec with an ``identification:`` section.
    plant : ParameterChoice
        The plant variation of this run (a validated ``plant:`` value).
    seed : int
        The run's seed (`_collection_seed`).
    filename : str
        How errors name the collection spec.

    Returns
    -------
    LoadedSpec
        The original spec with ``trajectory`` = the excitation with ``repeat``
        multiplied by ``repeats``, ``controller`` = the driving controller
        (``controllers``, ``identification`` and ``initial`` dropped,
        ``simulation.duration`` unset: the excitation sets it), ``plant``,
        ``seed``, ``sensors`` = ``identification.sensors`` when given, and
        ``name`` ``<name>-identify``. Its ``resolved_yaml`` is that spec
        dumped from the model (the keys set, as `load_spec` reads them back).

    Raises
    ------
    SpecError
        The repeated excitation does not validate (path ``trajectory…`` of
        the collection spec).
    """
    spec = loaded.spec
    ident = spec.identification
    excitation = _validated(ident.excitation, {"repeat": ident.excitation.repeat * ident.repeats}, "trajectory")
    update: dict[str, Any] = {
        "name": f"{spec.name}-identify",
        "trajectory": excitation,
        "controller": ident.controller,
        "controllers": None,
        "identification": None,
        "initial": InitialSpec(),
        "plant": plant,
        "seed": seed,
    }
    if spec.simulation.duration is not None:
        update["simulation"] = _validated(spec.simulation, {}, "simulation", drop="duration")
    if ident.sensors is not None:
        update["sensors"] = ident.sensors
    sub = spec.model_copy(update=update)
    data = sub.model_dump(mode="json", by_alias=True, exclude_unset=True)
    for key in ("controllers", "identification", "initial"):  # unset in the collection spec: dropped
        data.pop(key, None)
    return LoadedSpec(
        spec=sub,
        path=None,
        base_dir=loaded.base_dir,
        resolved_yaml=dump_yaml(data),
        data=data,
        marks=None,
        filename=filename,
        limits=loaded.limits,
    )


def _validated(model: Any, update: dict[str, Any], path: str, drop: str | None = None) -> Any:
    """A validated copy of the spec model ``model`` with ``update`` and without the key ``drop``.

    The copy has the keys set that ``model`` had (plus ``update``'s), so that
    validators reading ``model_fields_set`` judge it as they judged ``model``.
    """
    data = {key: value for key, value in model.model_dump(by_alias=True, exclude_unset=True).items() if key != drop}
    try:
        return type(model).model_validate({**data, **update})
    except ValidationError as err:
        first = err.errors()[0]
        loc = format_path([path, *first["loc"]])
        raise SpecError(first["msg"], path=loc) from None


def _collection_sections(
    ident: Any, plants: list[Any] | int | None, role: str, index: int
) -> dict[str, tuple[str | int, ...]]:
    """Where each section of collection run ``index`` comes from in the spec (key-path tuples)."""
    key = "plants" if role == "train" else "validation_plants"
    if plants is None:
        plant: tuple[str | int, ...] = ("plant",)
    elif isinstance(plants, int):
        plant = ("identification", key)
    else:
        plant = ("identification", key, index)
    sections = {
        "trajectory": ("identification", "excitation"),
        "controller": ("identification", "controller"),
        "plant": plant,
    }
    if ident.sensors is not None:
        sections["sensors"] = ("identification", "sensors")
    return sections


def _source_path(path: str | None, sections: dict[str, tuple[str | int, ...]]) -> str:
    """The spec key of an error at ``path`` of a collection spec (its section mapped by ``sections``)."""
    loc = path_to_loc(path or "")
    if not loc:
        return "identification"
    head = sections.get(loc[0])
    return format_path(head + loc[1:]) if head is not None else path


def _plant_choices(plants: list[Any] | int | None, default: Any) -> list[Any]:
    """The plant choices of a collection: the validated ``plants`` list, N random draws, or the spec's plant."""
    if plants is None:
        return [default]
    if isinstance(plants, int):
        return ["random"] * plants
    return list(plants)


def _collection_seed(seed: int, role: str, index: int) -> int:
    stream = 1000 + index if role == "train" else 2000 + index
    return int(np.random.SeedSequence([seed, stream]).generate_state(1)[0])


def _write_set(uset: UncertaintySet, robot: Robot, out_dir: Path, name: str) -> Path:
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%S.%fZ")
    path = unique_path(out_dir / f"{name}-identified-{stamp}.yaml")
    write_uncertainty_yaml(uset, robot, path)
    uset.provenance["file"] = str(path)
    return path
