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

With ``identification.select`` (issue 25; seed 001 §IV: "choose test cases
that bring the most probable improvements using Bayesian optimization") the
training data are chosen by `robctl.identify.active.select_tests`: each test
is one run of the driving controller on the spec's ``plant:`` with the test
space's trajectory at the chosen point (`test_spec`), built as a campaign
task (`robctl.campaign.RunTask`) and run by the caller's task runner
(``robctl run`` passes `robctl.campaign.task_runner`: in process, on a local
Dask cluster or on a scheduler; without one, each test runs here, in order),
read back with the fit's filter, and the set refitted on the baseline (the
excitation's collection runs, when given) and the tests whose data joined
the training set. The pipeline never imports the campaign executor (which
sits above it: campaigns aggregate with `robctl.compare`, which runs specs
with `run_spec`).
"""

from __future__ import annotations

import datetime as _dt
import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import TypeAdapter, ValidationError

from .errors import SpecError
from .experiment import STREAM_NOMINAL, Experiment, build_experiment, rng_for
from .identify import (
    FitOptions,
    IdentificationResult,
    Samples,
    Structure,
    attach_ingest,
    box_structure,
    identify,
    identify_files,
    prepare_samples,
    structure_from_set,
    structure_from_spec,
    write_uncertainty_yaml,
)
from .robots import Dynamics, Robot
from .runlog import unique_path
from .runner import Progress, RunResult, default_output_path, run_controller, run_experiment
from .spec import InitialSpec, LoadedSpec, path_to_loc
from .status import RunStatus
from .trajectories import TrajectorySpec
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
        (N·m per joint), ``test_end``, ``warnings``; with
        ``identification.select``, ``select``: the test selection's block
        (`robctl.identify.active.SelectionResult.report`).
    set_path : Path
        The identified set, written as an uncertainty YAML
        (``<name>-identified-<stamp>.yaml``, usable as ``uncertainty: {from: …}``).
    test_files : tuple of Path
        With ``identification.select``: every test's run file, in test order
        (``<name>-identify-test<i>-<stamp>.h5``, i the test's 0-based index);
        those whose data joined the training set are in ``train_files`` too.
    """

    train_files: tuple[Path, ...]
    validation_files: tuple[Path, ...]
    training_containment: float
    validation_containment: float | None
    report: dict[str, Any]
    set_path: Path
    test_files: tuple[Path, ...] = field(default=())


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
        exp, outcome = identification_step(exp, out_dir, progress, run_tasks)
    return SpecResult(run_experiment(exp, out_dir, progress=progress), outcome)


def identification_step(
    exp: Experiment,
    out_dir: Path,
    progress: Progress | None = None,
    run_tasks: TaskRunner | None = None,
) -> tuple[Experiment, IdentificationOutcome]:
    """The ``identification:`` step of a spec: collect, fit, and hand back the experiment to run.

    Data are collected on each plant of the plan (`collect_data`, one run
    file each, in ``out_dir``), the bounds fitted (`robctl.identify.identify`),
    the set written to ``<out_dir>/<name>-identified-<stamp>.yaml``, and the
    experiment returned with the identified set as its uncertainty and
    ``nominal:`` re-chosen from it. The true plant is untouched. With
    ``identification.select`` the training data are the excitation's runs
    (when given) and the tests chosen by `select_step` (``run_tasks``: how they run).
    """
    loaded, ident = exp.loaded, exp.spec.identification
    _check_plan(exp)
    structure = _plan_structure(exp, ident.fit)
    train = collect_data(exp, ident.plants, "train", out_dir, progress) if ident.excitation is not None else []
    held = (
        collect_data(exp, ident.validation_plants, "validation", out_dir, progress) if ident.validation_plants else []
    )
    tests: list[Path] = []
    if ident.select is not None:
        result, added, tests = select_step(exp, structure, train, held, out_dir, progress, run_tasks)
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
        raise exp.loaded.locate(SpecError(err.message, path=_fit_path(err.path))) from None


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
    ident = loaded.spec.identification
    excitation = _validated(ident.excitation, {"repeat": ident.excitation.repeat * ident.repeats}, "trajectory")
    return _derived_spec(loaded, excitation, plant, seed, filename)


def test_spec(loaded: LoadedSpec, trajectory: dict[str, Any], seed: int, filename: str) -> LoadedSpec:
    """The spec of one test of ``identification.select``: as `collection_spec`, with the test's trajectory.

    Parameters
    ----------
    loaded : LoadedSpec
        The spec with an ``identification.select`` section.
    trajectory : dict
        The test's trajectory spec data (`robctl.identify.active.Space.trajectory` at its point).
    seed : int
        The test's seed (`test_seed`: from the spec's seed and the test's index).
    filename : str
        How errors name the test spec.

    Returns
    -------
    LoadedSpec
        ``trajectory`` = the test's (once, not repeated), ``controller`` =
        the driving controller, ``plant`` = the spec's ``plant:``, and the
        rest as `collection_spec`.

    Raises
    ------
    SpecError
        The trajectory does not validate (path ``trajectory…`` of the test spec).
    """
    try:
        validated = TypeAdapter(TrajectorySpec).validate_python(trajectory)
    except ValidationError as err:
        first = err.errors()[0]
        loc = [part for part in first["loc"] if part != trajectory.get("kind")]
        raise SpecError(first["msg"], path=format_path(["trajectory", *loc])) from None
    return _derived_spec(loaded, validated, loaded.spec.plant, seed, filename)


def _derived_spec(loaded: LoadedSpec, trajectory: Any, plant: Any, seed: int, filename: str) -> LoadedSpec:
    """The spec of one run of the driving controller on ``trajectory`` (`collection_spec`, `test_spec`)."""
    spec = loaded.spec
    ident = spec.identification
    update: dict[str, Any] = {
        "name": f"{spec.name}-identify",
        "trajectory": trajectory,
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


# -- identification.select: tests chosen by the loop, each a campaign task ---------------------------------

TaskRunner = Callable[[Sequence[Any]], list[dict[str, Any]]]
"""``run_tasks(tasks) -> records``: run campaign tasks (`RunTask`), their records (``status``, ``file``…) in task order."""

TEST_STREAM = 3000
"""SeedSequence key of test i is ``[spec seed, TEST_STREAM + i]`` (train plants 1000 + i, validation 2000 + i)."""


def test_seed(seed: int, index: int) -> int:
    """The seed of test ``index`` (0-based) of a spec with ``seed``: from the index, never from completion order."""
    return int(np.random.SeedSequence([seed, TEST_STREAM + index]).generate_state(1)[0])


def select_step(
    exp: Experiment,
    structure: Structure,
    baseline: list[Path],
    held: list[Path],
    out_dir: Path,
    progress: Progress | None = None,
    run_tasks: TaskRunner | None = None,
) -> tuple[IdentificationResult, list[Path], list[Path]]:
    """Choose, run and fit the tests of ``identification.select`` (`robctl.identify.active.select_tests`).

    Parameters
    ----------
    exp, structure : Experiment, Structure
        The spec's experiment (robot, ``plant:``, ``identification``); the fit's generators and prior.
    baseline : list of Path
        Run files of the excitation's collection runs (training data from the start; may be empty).
    held : list of Path
        Run files of the validation plants (only checked).
    out_dir : Path
        Where the tests' run files go (``<name>-identify-test<i>-<stamp>.h5``).
    progress : callable, optional
        ``progress("identify-tests", done, budget)`` after each batch.
    run_tasks : callable, optional
        ``run_tasks(tasks) -> records`` in task order (`robctl.campaign.task_runner`); default
        `run_test_tasks` (in this process, in order).

    Returns
    -------
    result, added, tests : IdentificationResult, list of Path, list of Path
        The final fit (its report with ``select``, the loop's JSON block, and the tests' limit warnings),
        the run files of the tests whose data joined the training set, and every test's run file (test order).

    Raises
    ------
    SpecError
        A bad ``select`` section, a test that does not build or run, or data that cannot be fitted (key, line).
    """
    from .identify.active import build_space, select_tests

    loaded, ident = exp.loaded, exp.spec.identification
    try:
        space = build_space(ident.select.space, exp.robot.n, "identification.select.space")
    except SpecError as err:
        raise loaded.locate(err) from None
    out_dir.mkdir(parents=True, exist_ok=True)
    tests = _TestRunner(exp, space, out_dir)
    baseline_samples = [tests.read(path, "identification.excitation", "identification.excitation") for path in baseline]

    fit_options = ident.fit
    validation = tests.read_all(held, "identification.validation_plants") if held else None

    def fit(training: Samples) -> IdentificationResult:
        """`identify` with ``identification.fit`` (as `identify_files` does, on samples read once)."""
        try:
            result = identify(exp.robot, training, structure, fit_options, validation)
        except SpecError as err:
            raise loaded.locate(SpecError(err.message, path=_fit_path(err.path))) from None
        attach_ingest(result.report, training, validation)
        return result

    def run_batch(points: list[np.ndarray], first_index: int) -> list[Samples]:
        batch = tests.run(points, first_index, run_tasks or run_test_tasks)
        if progress is not None:
            progress("identify-tests", len(tests.files), ident.select.budget)
        return batch

    selection = select_tests(
        space, ident.select, run_batch, fit, exp.robot, baseline_samples, lambda i: str(tests.files[i])
    )
    result = selection.fit
    result.report["select"] = _plain(selection.report())
    result.report["warnings"] = list(result.report.get("warnings", [])) + tests.warnings + selection.warnings
    added = [tests.files[t.index] for t in selection.tests if t.added]
    return result, added, list(tests.files)


class _TestRunner:
    """Builds the tests of ``identification.select`` as campaign tasks, runs them, reads their data."""

    def __init__(self, exp: Experiment, space: Any, out_dir: Path) -> None:
        self.exp, self.space, self.out_dir = exp, space, out_dir
        self.files: list[Path] = []
        self.warnings: list[str] = []
        self.sections = {
            "trajectory": ("identification", "select", "space", "trajectory"),
            "controller": ("identification", "controller"),
            "plant": ("plant",),
        }
        if exp.spec.identification.sensors is not None:
            self.sections["sensors"] = ("identification", "sensors")

    def run(self, points: list[np.ndarray], first_index: int, execute: Any) -> list[Samples]:
        """Run the tests ``first_index``, ``first_index + 1``, … at ``points``; their samples in order."""
        if first_index != len(self.files):
            raise ValueError(f"test {first_index} asked for after {len(self.files)} tests")
        tasks = [self.task(x, first_index + k) for k, x in enumerate(points)]
        records = execute(tasks)
        samples = []
        for task, record in zip(tasks, records):
            self.check(task.index, record)
            self.files.append(Path(record["file"]))
            samples.append(self.read(Path(record["file"]), f"identification.select (test {task.index})"))
        return samples

    def task(self, x: np.ndarray, index: int) -> Any:
        """The campaign task of test ``index`` at point ``x``; built here first (errors, limit warnings)."""
        from .campaign.plan import RunTask, sha256_text, shared_key
        from .spec import spec_from_data

        exp = self.exp
        loaded, spec = exp.loaded, exp.spec
        where = f"identification (test {index})"
        try:
            sub = test_spec(
                loaded, self.space.trajectory(x), test_seed(spec.seed, index), f"{loaded.filename}: {where}"
            )
            checked = spec_from_data(sub.data, None, sub.filename, loaded.base_dir, limits=loaded.limits)
            built = build_experiment(checked)
            if index == 0:  # the driving controller's settings, once (an error names identification.controller)
                built.make_controller(0)
        except SpecError as err:
            raise loaded.locate(SpecError(f"{where}: {err.message}", path=self._source(err.path))) from None
        self.warnings += [f"{where}: {w}" for w in built.limit_warnings]
        path = default_output_path(self.out_dir, spec.name, f"identify-test{index}")
        return RunTask(
            index,
            0,
            "identify-test",
            checked.spec.controller.display_name,
            (),
            checked.data,
            checked.filename,
            str(loaded.base_dir) if loaded.base_dir else None,
            str(unique_path(path)),
            sha256_text(checked.resolved_yaml),
            shared_key(checked.data),
            1.0,
            loaded.limits,
        )

    def _source(self, path: str | None) -> str:
        """The spec key of a test spec's error: a searched parameter's bound, or the section it came from."""
        loc = path_to_loc(path or "")
        bounds = self.exp.spec.identification.select.space.bounds
        if len(loc) >= 2 and loc[0] == "trajectory" and loc[1] in bounds:
            return format_path(("identification", "select", "space", "bounds", loc[1]))
        return _source_path(path, self.sections)

    def check(self, index: int, record: dict[str, Any]) -> None:
        """Refuse a test that did not end ``ok`` (as a collection run)."""
        status, why = record["status"], record.get("error") or record.get("reason") or ""
        if status == RunStatus.INTERRUPTED:
            raise KeyboardInterrupt
        if status != RunStatus.OK:
            diverged = status == RunStatus.DIVERGED
            hint = " (driving controller too weak, or the test space too aggressive?)" if diverged else ""
            message = f"identification test {index} ended {status}{': ' + why if why else ''}{hint}"
            path = "identification.controller" if diverged else "identification.select"
            raise self.exp.loaded.locate(SpecError(message, path=path))

    def read(self, path: Path, where: str, short: str = "identification.select.space") -> Samples:
        """A run file's samples with the fit's filter (as `identify_files`); too short: an error naming ``short``."""
        return self.read_all([path], where, short)

    def read_all(self, paths: list[Path], where: str, short: str | None = None) -> Samples:
        """Run files' samples, concatenated in order (`prepare_samples`)."""
        fit = self.exp.spec.identification.fit
        try:
            return prepare_samples(paths, self.exp.robot, fit.filter, fit.stride)
        except SpecError as err:
            path = short if err.path is None and short else _fit_path(err.path)
            raise self.exp.loaded.locate(SpecError(f"{where}: {err.message}", path=path)) from None


def run_test_tasks(tasks: Sequence[Any]) -> list[dict[str, Any]]:
    """Run test tasks one after the other in this process (the default `TaskRunner`).

    Each task's spec is built and run as `robctl.campaign.execute_task` does
    (`spec_from_data`, `build_experiment`, `run_controller` with a fresh
    controller), so its run file is the same whichever runner ran it. An
    error is a record (``status: error``), as on the campaign executor.
    """
    from .spec import spec_from_data

    records = []
    for task in tasks:
        record = {"index": task.index, "file": task.path, "status": RunStatus.ERROR, "error": "", "reason": ""}
        try:
            loaded = spec_from_data(
                task.data, {}, task.filename, Path(task.base_dir) if task.base_dir else None, limits=task.limits
            )
            exp = build_experiment(loaded)
            result = run_controller(exp, exp.make_controller(0), Path(task.path))
        except SpecError as err:
            record["error"] = f"SpecError: {'; '.join(err.errors)}"
        else:
            record.update(status=result.status, file=str(result.path), reason=result.reason)
        records.append(record)
    return records


def _plain(value: Any) -> Any:
    """``value`` as plain JSON data (numpy scalars and arrays to floats and lists)."""
    return json.loads(json.dumps(value, default=lambda v: v.tolist() if hasattr(v, "tolist") else str(v)))
