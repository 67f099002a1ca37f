"""The ``identification.select`` step: tests chosen by the active identification loop, each a robctl run.

Source: seeds/001_061f90cfaac33ab3.txt §IV ("choose test cases that bring the
most probable improvements using Bayesian optimization"). The loop is
`robctl.identification.active.select_tests`; this module makes each of its tests a
run of the driving controller on the spec's ``plant:`` with the test space's
trajectory at the chosen point (`robctl.pipeline_specs.test_spec`), built as
a campaign task (`robctl.campaign.RunTask`) and run by the caller's task
runner (``robctl run`` passes `robctl.campaign.task_runner`: in process, on a
local Dask cluster or on a scheduler; without one, `run_test_tasks` runs each
here, in order), read back with the fit's filter, and the set refitted on the
baseline and the tests whose data joined the training set. It never imports
the campaign executor, which sits above it (campaigns aggregate with
`robctl.comparison`, which runs specs with `robctl.pipeline.run_spec`).
"""

from __future__ import annotations

import shlex
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .errors import SpecError
from .experiment import Experiment, build_experiment
from .identification import IdentificationResult, Samples, Structure, attach_ingest, identify, prepare_samples
from .pipeline_specs import fit_path, source_path, test_seed, test_spec
from .plain import to_plain
from .runlog import finished_run, unique_path
from .runner import Progress, default_output_path, finished_output, run_controller
from .spec import path_to_loc
from .status import RunStatus
from .yamlio import format_path

TaskRunner = Callable[[Sequence[Any]], list[dict[str, Any]]]
"""``run_tasks(tasks) -> records``: run campaign tasks (`RunTask`), their records (``status``, ``file``…) in task order."""


def select_step(
    exp: Experiment,
    structure: Structure,
    baseline: list[Path],
    held: list[Path],
    out_dir: Path,
    progress: Progress | None = None,
    run_tasks: TaskRunner | None = None,
    reused: list[Path] | None = None,
) -> tuple[IdentificationResult, list[Path], list[Path]]:
    """Choose, run and fit the tests of ``identification.select`` (`robctl.identification.active.select_tests`).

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
    reused : list of Path, optional
        A resume: a test whose resolved spec matches a finished run file in
        ``out_dir`` (`robctl.runner.finished_output`) is read from it, not run,
        and its file appended here. The loop is deterministic in the tests'
        data, so it replays the same choices up to the first test not found.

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
    from .identification.active import build_space, select_tests

    loaded, ident = exp.loaded, exp.spec.identification
    try:
        space = build_space(ident.select.space, exp.robot.n, "identification.select.space")
    except SpecError as err:
        raise loaded.locate(err) from None
    out_dir.mkdir(parents=True, exist_ok=True)
    tests = _TestRunner(exp, space, out_dir, reused)
    baseline_samples = [tests.read(path, "identification.excitation", "identification.excitation") for path in baseline]

    fit_options = ident.fit
    validation = tests.read_all(held, "identification.validation_plants") if held else None

    def fit(training: Samples) -> IdentificationResult:
        """`identify` with ``identification.fit`` (as `identify_files` does, on samples read once)."""
        try:
            result = identify(exp.robot, training, structure, fit_options, validation)
        except SpecError as err:
            raise loaded.locate(SpecError(err.message, path=fit_path(err.path))) from None
        attach_ingest(result.report, training, validation)
        return result

    def run_batch(points: list[np.ndarray], first_index: int) -> list[Samples]:
        batch = tests.run(points, first_index, run_tasks or run_test_tasks)
        if progress is not None:
            progress("identify-tests", len(tests.files), ident.select.budget)
        return batch

    try:
        selection = select_tests(
            space, ident.select, run_batch, fit, exp.robot, baseline_samples, lambda i: str(tests.files[i])
        )
    except KeyboardInterrupt:  # say what is kept: the finished tests' files, the interrupted ones (readable), no set
        batch = [task for task in tests.running if Path(task.path).exists()]  # finished or cut short by the signal
        done = [task for task in batch if finished_run(Path(task.path), task.spec_sha256) is not None]
        stopped = len(batch) - len(done)
        raise KeyboardInterrupt(
            f"{len(tests.files) + len(done)} identification test(s) finished"
            + (f", {stopped} interrupted (marked interrupted in its file)" if stopped else "")
            + f"; their run files are kept in {out_dir} ({exp.spec.name}-identify-test<i>-….h5); no set was written;"
            f" continue with robctl run {shlex.quote(exp.loaded.filename)} --resume {shlex.quote(str(out_dir))}"
        ) from None
    result = selection.fit
    result.report["select"] = to_plain(selection.report())
    result.report["warnings"] = list(result.report.get("warnings", [])) + tests.warnings + selection.warnings
    added = [tests.files[t.index] for t in selection.tests if t.added]
    return result, added, list(tests.files)


class _TestRunner:
    """Builds the tests of ``identification.select`` as campaign tasks, runs them, reads their data."""

    def __init__(self, exp: Experiment, space: Any, out_dir: Path, reused: list[Path] | None = None) -> None:
        self.exp, self.space, self.out_dir, self.reused = exp, space, out_dir, reused
        self.files: list[Path] = []
        self.running: list[Any] = []  # the tasks of the batch being run (an interrupt leaves some finished, some not)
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
        found = {} if self.reused is None else {t.index: r for t in tasks if (r := self.finished(t)) is not None}
        if self.reused is not None:
            self.reused += [Path(record["file"]) for record in found.values()]
        todo = [task for task in tasks if task.index not in found]
        self.running = todo
        ran = iter(execute(todo) if todo else [])
        records = [found.get(task.index) or next(ran) for task in tasks]
        samples = []
        for task, record in zip(tasks, records):
            self.check(task.index, record)
            self.files.append(Path(record["file"]))
            samples.append(self.read(Path(record["file"]), f"identification.select (test {task.index})"))
        self.running = []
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
        path = default_output_path(self.out_dir, spec.name, identify_test_label(index))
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

    def finished(self, task: Any) -> dict[str, Any] | None:
        """The record of a finished run file of ``task`` in the output directory (a resume), or None."""
        run = finished_output(self.out_dir, self.exp.spec.name, identify_test_label(task.index), task.spec_sha256)
        if run is None:
            return None
        return {
            "index": task.index,
            "file": str(run.path),
            "status": run.attrs["status"],
            "reason": run.attrs.get("reason", ""),
        }

    def _source(self, path: str | None) -> str:
        """The spec key of a test spec's error: a searched parameter's bound, or the section it came from."""
        loc = path_to_loc(path or "")
        bounds = self.exp.spec.identification.select.space.bounds
        if len(loc) >= 2 and loc[0] == "trajectory" and loc[1] in bounds:
            return format_path(("identification", "select", "space", "bounds", loc[1]))
        return source_path(path, self.sections)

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
            path = short if err.path is None and short else fit_path(err.path)
            raise self.exp.loaded.locate(SpecError(f"{where}: {err.message}", path=path)) from None


def identify_test_label(index: int) -> str:
    """The label in test ``index``'s run file name (``<name>-identify-test<index>-<stamp>.h5``)."""
    return f"identify-test{index}"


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
