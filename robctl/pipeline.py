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

import copy
import datetime as _dt
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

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
from .spec import LoadedSpec, spec_from_data
from .status import RunStatus
from .uncertainty import UncertaintySet, choose_parameters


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


def identification_step(exp: Experiment, out_dir: Path,
                        progress: Progress | None = None) -> tuple[Experiment, IdentificationOutcome]:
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
    held = collect_data(exp, ident.validation_plants, "validation", out_dir, progress) \
        if ident.validation_plants else []
    try:
        result = identify_files(train, exp.robot, structure, ident.fit, held or None)
    except SpecError as err:
        raise loaded.locate(SpecError(err.message, path=_fit_path(err.path))) from None
    uset = result.uset
    uset.provenance["report"] = {key: result.report[key] for key in
                                 ("training", "validation", "mean_width", "disturbance", "warnings")}
    set_path = _write_set(uset, exp.robot, out_dir, exp.spec.name)
    try:
        nominal = choose_parameters(exp.spec.nominal, uset, exp.robot, rng_for(exp.spec.seed, STREAM_NOMINAL),
                                    exp.plant.theta, "nominal")
    except SpecError as err:
        raise loaded.locate(err) from None
    validation = result.report.get("validation")
    outcome = IdentificationOutcome(tuple(train), tuple(held), result.report["training"]["contained_fraction"],
                                    validation["contained_fraction"] if validation else None,
                                    result.report, set_path)
    return replace(exp, uncertainty=uset, nominal=Dynamics(exp.robot, nominal),
                   plant_in_set=bool(uset.parameters.contains(exp.plant.theta))), outcome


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
        return structure_from_spec(fit.structure, exp.robot, exp.loaded.base_dir,
                                   "identification.fit.structure")
    except SpecError as err:
        raise exp.loaded.locate(SpecError(err.message, path=f"identification.fit.structure.{err.path}"
                                          if err.path else "identification.fit.structure")) from None


def collect_data(exp: Experiment, plants: list[Any] | int | None, role: str, out_dir: Path,
                 progress: Progress | None = None) -> list[Path]:
    """Run the driving controller on the excitation for each plant; the run files' paths.

    Each plant gets its own spec (the original with ``trajectory`` = the
    excitation repeated ``repeats`` times, ``controller`` = the driving
    controller, ``plant`` = the variation, a seed derived from the spec's
    seed, plant index and role, ``sensors`` of the plan) so that every run
    file records exactly how its data were made. Each is built and run
    directly (`build_experiment`, `run_controller`).
    """
    loaded = exp.loaded
    raw = loaded.data["identification"]
    choices = _plant_choices(plants, raw.get("plants" if role == "train" else "validation_plants"),
                             loaded.data.get("plant", "center"))
    paths = []
    for i, choice in enumerate(choices):
        data = _collection_data(loaded.data, raw, choice, _collection_seed(exp.spec.seed, role, i))
        where = f"identification ({role} plant {i + 1}/{len(choices)})"
        label = f"identify-{role}{i + 1}"
        cb = (lambda k, total, _w=label: progress(_w, k, total)) if progress else None
        try:
            sub = build_experiment(spec_from_data(data, None, f"{loaded.filename}: {where}", loaded.base_dir,
                                                  limits=loaded.limits))
            result = run_controller(sub, sub.make_controller(0),
                                    default_output_path(out_dir, exp.spec.name, label), cb)
        except SpecError as err:
            raise loaded.locate(SpecError(f"{where}: {err.message}",
                                          path=_collection_path(err.path, role, i))) from None
        if result.status != RunStatus.OK:
            raise loaded.locate(SpecError(
                f"data collection on {role} plant {i + 1} ended {result.status}"
                f"{': ' + result.reason if result.reason else ''} (driving controller too weak, or excitation "
                "too aggressive?)", path="identification.controller"))
        paths.append(result.path)
    return paths


def _collection_path(path: str | None, role: str, index: int) -> str:
    """Where in the spec an error of a collection run's spec comes from."""
    head, _, rest = (path or "").partition(".")
    plants = f"identification.{'plants' if role == 'train' else 'validation_plants'}[{index}]"
    where = {"trajectory": "identification.excitation", "controller": "identification.controller",
             "sensors": "identification.sensors", "plant": plants}.get(head)
    if where is None:
        return path or "identification"
    return f"{where}.{rest}" if rest else where


def _plant_choices(plants: list[Any] | int | None, raw: Any, default: Any) -> list[Any]:
    if plants is None:
        return [default]
    if isinstance(plants, int):
        return ["random"] * plants
    return list(raw)


def _collection_seed(seed: int, role: str, index: int) -> int:
    stream = 1000 + index if role == "train" else 2000 + index
    return int(np.random.SeedSequence([seed, stream]).generate_state(1)[0])


def _collection_data(spec_data: dict[str, Any], raw: dict[str, Any], plant: Any, seed: int) -> dict[str, Any]:
    data = {key: copy.deepcopy(value) for key, value in spec_data.items()
            if key not in ("identification", "controllers", "controller", "initial")}
    excitation = copy.deepcopy(raw["excitation"])
    excitation["repeat"] = int(excitation.get("repeat", 1)) * int(raw.get("repeats", 1))
    data.update(trajectory=excitation, controller=copy.deepcopy(raw["controller"]), plant=plant, seed=seed)
    data["name"] = f"{spec_data['name']}-identify"
    if raw.get("sensors") is not None:
        data["sensors"] = copy.deepcopy(raw["sensors"])
    if isinstance(data.get("simulation"), dict):
        data["simulation"] = {k: v for k, v in data["simulation"].items() if k != "duration"}
    return data


def _write_set(uset: UncertaintySet, robot: Robot, out_dir: Path, name: str) -> Path:
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%S.%fZ")
    path = unique_path(out_dir / f"{name}-identified-{stamp}.yaml")
    write_uncertainty_yaml(uset, robot, path)
    uset.provenance["file"] = str(path)
    return path
