"""Run a spec: the ``identification:`` step (collect data, fit the set), then the controllers.

Source of the identification step: seeds/001_061f90cfaac33ab3.txt (Giusti,
Liu, Althoff), §III-C and §IV: an arbitrary controller tracks an excitation
trajectory on the true robot, the tightest reachset-conformant set is fitted
to the measured positions and torques (`robctl.identification`), and the
controllers then run with the identified set.

This module sits above the runner: `run_spec` builds the experiment, runs
the identification step when the spec has one (each data-collection run is
built with `robctl.experiment.build_experiment` and run with
`robctl.runner.run_controller`), then runs every controller with
`robctl.runner.run_experiment`. The runner knows nothing of identification.

With ``identification.select`` the training data are chosen test by test
by active identification (`robctl.pipeline_select.select_step`, seed 001
§IV). The specs of the step's runs are derived in `robctl.pipeline_specs`.
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from .errors import SpecError
from .experiment import STREAM_NOMINAL, Experiment, build_experiment, rng_for
from .identification import (
    FitOptions,
    IdentificationResult,
    Structure,
    box_structure,
    identify_files,
    structure_from_set,
    structure_from_spec,
    write_uncertainty_yaml,
)
from .pipeline_select import TaskRunner, select_step
from .pipeline_specs import collection_sections, collection_seed, collection_spec, fit_path, source_path
from .robots import Dynamics, Robot
from .runlog import unique_path
from .runner import (
    Progress,
    RunResult,
    default_output_path,
    finished_output,
    run_controller,
    run_experiment,
    spec_sha256,
)
from .spec import LoadedSpec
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
        (`robctl.identification.containment`); NaN counts as outside.
    validation_containment : float or None
        The same on the held-out data; None without validation plants.
    report : dict
        The JSON-ready report of `robctl.identification.identify`: ``robot``,
        ``samples``, ``structure``, ``norm``, ``objective``, ``solver``,
        ``generators`` (identified vs prior intervals), ``disturbance``,
        ``training`` / ``validation`` (containment dicts), ``mean_width``
        (N·m per joint), ``test_end``, ``warnings``; with
        ``identification.select``, ``select``: the test selection's block
        (`robctl.identification.active.SelectionResult.report`).
    set_path : Path
        The identified set, written as an uncertainty YAML
        (``<name>-identified-<stamp>.yaml``, usable as ``uncertainty: {from: …}``).
    test_files : tuple of Path
        With ``identification.select``: every test's run file, in test order
        (``<name>-identify-test<i>-<stamp>.h5``, i the test's 0-based index);
        those whose data joined the training set are in ``train_files`` too.
    reused : tuple of Path
        With ``reuse``: the collection and test runs taken from finished run
        files already in the output directory instead of being run again.
    """

    train_files: tuple[Path, ...]
    validation_files: tuple[Path, ...]
    training_containment: float
    validation_containment: float | None
    report: dict[str, Any]
    set_path: Path
    test_files: tuple[Path, ...] = field(default=())
    reused: tuple[Path, ...] = field(default=())


@dataclass(frozen=True)
class SpecResult:
    """What `run_spec` returns: one `RunResult` per controller, and the identification step's outcome."""

    runs: list[RunResult]
    identification: IdentificationOutcome | None = None


def run_spec(
    loaded: LoadedSpec,
    out_dir: Path = Path("runs"),
    progress: Progress | None = None,
    run_tasks: TaskRunner | None = None,
    reuse: bool = False,
) -> SpecResult:
    """Run a loaded spec: its identification step if it has one, then every controller.

    Parameters
    ----------
    loaded : LoadedSpec
        The spec (overrides applied).
    out_dir : Path
        Directory of the run files, the collection runs and the identified set.
    progress : callable, optional
        ``progress(label, done, total)`` per run (collection runs included).
    run_tasks : callable, optional
        With ``identification.select``: ``run_tasks(tasks) -> records`` runs
        a batch of tests (campaign tasks, `RunTask`) and returns their records in
        task order, e.g. `robctl.campaign.task_runner` (Dask); default: each
        test runs in this process (`run_test_tasks`).
    reuse : bool
        Resume the identification step in ``out_dir``: a collection run or
        test whose resolved spec matches a finished run file there
        (`robctl.runner.finished_output`) is read from that file, not run
        again, so an interrupted step continues where it stopped with the same
        choices and the same set. The controllers' runs always run.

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
        exp, outcome = identification_step(exp, out_dir, progress, run_tasks, reuse)
    return SpecResult(run_experiment(exp, out_dir, progress=progress), outcome)


def identification_step(
    exp: Experiment,
    out_dir: Path,
    progress: Progress | None = None,
    run_tasks: TaskRunner | None = None,
    reuse: bool = False,
) -> tuple[Experiment, IdentificationOutcome]:
    """The ``identification:`` step of a spec: collect, fit, and hand back the experiment to run.

    Data are collected on each plant of the plan (`collect_data`, one run
    file each, in ``out_dir``), the bounds fitted (`robctl.identification.identify`),
    the set written to ``<out_dir>/<name>-identified-<stamp>.yaml``, and the
    experiment returned with the identified set as its uncertainty and
    ``nominal:`` re-chosen from it. The true plant is untouched. With
    ``identification.select`` the training data are the excitation's runs
    (when given) and the tests chosen by `select_step` (``run_tasks``: how they run).
    ``reuse``: finished runs in ``out_dir`` stand for the runs they are (`run_spec`).
    """
    loaded, ident = exp.loaded, exp.spec.identification
    _check_plan(exp)
    structure = _plan_structure(exp, ident.fit)
    reused: list[Path] | None = [] if reuse else None  # the finished runs a resume takes, appended as taken
    train = collect_data(exp, ident.plants, "train", out_dir, progress, reused) if ident.excitation is not None else []
    held = (
        collect_data(exp, ident.validation_plants, "validation", out_dir, progress, reused)
        if ident.validation_plants
        else []
    )
    tests: list[Path] = []
    if ident.select is not None:
        result, added, tests = select_step(exp, structure, train, held, out_dir, progress, run_tasks, reused)
        train = [*train, *added]
    else:
        result = _fit_files(exp, train, structure, held)
    uset = result.uset
    uset.provenance["report"] = {
        key: result.report[key]
        for key in (
            "training",
            "validation",
            "mean_width",
            "disturbance",
            "warnings",
            "test_end",
            "generators",
            "select",
        )
        if key in result.report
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
        tuple(tests),
        tuple(reused or ()),
    )
    return replace(
        exp,
        uncertainty=uset,
        nominal=Dynamics(exp.robot, nominal),
        plant_in_set=bool(uset.parameters.contains(exp.plant.theta)),
    ), outcome


def _check_plan(exp: Experiment) -> None:
    """Without ``excitation`` (a ``select`` step of tests only) nothing collects on ``plants``/``validation_plants``."""
    ident = exp.spec.identification
    for key in [k for k in ("plants", "validation_plants") if getattr(ident, k)] if ident.excitation is None else []:
        message = f"{key} are the plants the excitation is collected on: give identification.excitation too, "
        message += f"or drop {key} (the tests of identification.select run on the spec's plant:)"
        raise exp.loaded.locate(SpecError(message, path=f"identification.{key}"))


def _fit_files(exp: Experiment, train: list[Path], structure: Structure, held: list[Path]) -> IdentificationResult:
    """`identify_files` with the spec's ``identification.fit``; an error names its ``identification.fit…`` key."""
    try:
        return identify_files(train, exp.robot, structure, exp.spec.identification.fit, held or None)
    except SpecError as err:
        raise exp.loaded.locate(SpecError(err.message, path=fit_path(err.path))) from None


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
    exp: Experiment,
    plants: list[Any] | int | None,
    role: str,
    out_dir: Path,
    progress: Progress | None = None,
    reused: list[Path] | None = None,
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
    ``identification.…`` key it comes from, with its YAML line. Given
    ``reused`` (a resume), a finished run of the same collection spec in
    ``out_dir`` is taken instead of running it again, and appended there.
    """
    loaded, spec = exp.loaded, exp.spec
    choices = _plant_choices(plants, spec.plant)
    paths = []
    for i, choice in enumerate(choices):
        where = f"identification ({role} plant {i + 1}/{len(choices)})"
        label = f"identify-{role}{i + 1}"
        cb = (lambda k, total, _w=label: progress(_w, k, total)) if progress else None
        sections = collection_sections(spec.identification, plants, role, i)
        try:
            sub = collection_spec(loaded, choice, collection_seed(spec.seed, role, i), f"{loaded.filename}: {where}")
            done = finished_output(out_dir, spec.name, label, spec_sha256(sub)) if reused is not None else None
            if done is not None and done.attrs["status"] == RunStatus.OK:
                reused.append(done.path)
                paths.append(done.path)
                continue
            sub_exp = build_experiment(sub)
            result = run_controller(
                sub_exp, sub_exp.make_controller(0), default_output_path(out_dir, spec.name, label), cb
            )
        except SpecError as err:
            raise loaded.locate(SpecError(f"{where}: {err.message}", path=source_path(err.path, sections))) from None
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


def _plant_choices(plants: list[Any] | int | None, default: Any) -> list[Any]:
    """The plant choices of a collection: the validated ``plants`` list, N random draws, or the spec's plant."""
    if plants is None:
        return [default]
    if isinstance(plants, int):
        return ["random"] * plants
    return list(plants)


def _write_set(uset: UncertaintySet, robot: Robot, out_dir: Path, name: str) -> Path:
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%S.%fZ")
    path = unique_path(out_dir / f"{name}-identified-{stamp}.yaml")
    write_uncertainty_yaml(uset, robot, path)
    uset.provenance["file"] = str(path)
    return path
