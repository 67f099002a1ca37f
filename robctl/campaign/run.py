"""Running a planned campaign: resume bookkeeping, execution, ``campaign.json``, interrupts.

`run_campaign` skips (on resume) the runs whose files are finished runs of
the same task, executes the rest in this process (one worker) or on Dask
(`robctl.campaign.cluster`), records every run as it completes and rewrites
``campaign.json`` at most every `SAVE_EVERY_S` seconds and at the end.
SIGTERM is handled like Ctrl-C (SIGINT): the open runs end as
``interrupted``, ``campaign.json`` is written, and the result says
``interrupted`` (the CLI exits with code 1). In process, the signal sets
the campaign's `robctl.interrupts.StopRequest`, which the simulator checks
once per sample and the loop before each run; with Dask it interrupts the
client's wait (KeyboardInterrupt), which then stops the workers
(`robctl.campaign.cluster.DaskExecutor.drain`).
"""

from __future__ import annotations

import contextlib
import math
import os
import time as _time
import uuid
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import SpecError
from ..interrupts import sigterm_as_keyboard_interrupt, stop_on_signals
from ..status import RunStatus
from .aggregate import aggregate
from .cluster import DaskExecutor, SchedulerLost, worker_start_method
from .execute import Batch, batch_tasks, clear_caches, execute_task
from .plan import CampaignPlan, RunTask
from .store import CAMPAIGN_FILE, CampaignWriteError, lock_campaign, record_head, resumable, write_campaign

SAVE_EVERY_S = 1.0
AUTO_MIN_TOTAL_S = {"fork": 3.0, "spawn": 10.0}
"""``--workers auto`` starts a cluster only for campaigns estimated longer than this, s, by how the local
cluster starts its workers (`robctl.campaign.cluster.worker_start_method`): forked workers are up in
about 0.2 s, spawned ones (or a forkserver's) in 1.5-2 s (benchmarks/campaign_scaling.py)."""

Progress = Callable[[int, int, dict[str, Any]], None]


@dataclass
class CampaignResult:
    """Records of every run (plan order) and the aggregate statistics per group."""

    plan: CampaignPlan
    records: list[dict[str, Any]]
    aggregate: list[dict[str, Any]]
    ran: int
    skipped: int
    interrupted: bool = False
    workers: int = 1
    notices: list[str] = field(default_factory=list)
    """What went wrong on the cluster and was repaired (a stalled worker restarted), one line each."""

    @property
    def path(self) -> Path:
        """The ``campaign.json`` file."""
        return self.plan.directory / CAMPAIGN_FILE

    @property
    def warnings(self) -> list[str]:
        """The distinct ``warning`` texts of the run records, in plan order (each worker reports its own)."""
        return list(dict.fromkeys([*self.notices, *(r["warning"] for r in self.records if r.get("warning"))]))


def choose_workers(requested: int | str, tasks: Sequence[RunTask]) -> int:
    """The number of worker processes: ``requested``, or for ``"auto"`` one per free core when worth it.

    ``auto``: 1 (in process) for fewer than two runs or an estimated total
    under `AUTO_MIN_TOTAL_S` (of the workers' start method); else the
    usable cores, at most one per run.
    """
    if requested == "auto":
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
        total = sum(t.cost_s for t in tasks)
        if len(tasks) < 2 or cores < 2 or total < AUTO_MIN_TOTAL_S["fork"]:
            return 1  # decided without importing Dask
        if total < AUTO_MIN_TOTAL_S["fork" if worker_start_method() == "fork" else "spawn"]:
            return 1
        return min(cores, len(tasks))
    if not isinstance(requested, int) or requested < 1:
        raise SpecError(f"must be a positive integer or 'auto' (got {requested!r})", path="--workers")
    return requested


def run_campaign(
    plan: CampaignPlan,
    workers: int | str = 1,
    scheduler: str | None = None,
    resume: bool = False,
    progress: Progress | None = None,
) -> CampaignResult:
    """Execute a planned campaign and write ``campaign.json``.

    Parameters
    ----------
    plan : CampaignPlan
        From `plan_campaign` (or `prepare_campaign`).
    workers : int or "auto"
        1: in process; more: a dask.distributed `LocalCluster` with this many
        single-threaded worker processes (ignored with ``scheduler``);
        ``"auto"``: `choose_workers`.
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
        On Ctrl-C or SIGTERM, the runs completed so far with ``interrupted = True``.

    Raises
    ------
    SpecError
        Another process runs the campaign of this directory (its lock,
        `robctl.campaign.store.lock_campaign`, names the PID), or new runs
        would replace existing files.

    Notes
    -----
    The campaign directory is locked from the first file looked at to the
    last ``campaign.json`` written, so two resumes of one directory never
    run at once (no run file twice, no record overwritten by another process).
    """
    with lock_campaign(plan.directory):
        return _run_locked(plan, workers, scheduler, resume, progress)


def _run_locked(
    plan: CampaignPlan, workers: int | str, scheduler: str | None, resume: bool, progress: Progress | None
) -> CampaignResult:
    """`run_campaign` with the directory's lock held."""
    (plan.directory / "runs").mkdir(parents=True, exist_ok=True)
    records: list[dict[str, Any]] = [record_head(t) for t in plan.tasks]
    if resume:
        todo = resumable(plan, records)
    else:
        clash = [t.path for t in plan.tasks if Path(t.path).exists()]
        if clash:
            raise SpecError(
                f"{plan.directory} already holds runs ({Path(clash[0]).name}…): use --resume to continue it",
                path="--resume",
            )
        todo = list(plan.tasks)
    count = 1 if scheduler is None and not todo else choose_workers(workers, todo)
    saver = _Saver(plan, records)
    saver.save(force=True)
    state = _Progress(plan, records, progress, len(plan.tasks) - len(todo))
    try:
        state.interrupted = _execute(todo, count, scheduler, plan, state, saver)
    except SchedulerLost:  # the finished runs are recorded (_execute): campaign.json keeps them
        saver.save(force=True)
        raise
    result = CampaignResult(
        plan,
        records,
        aggregate(records),
        state.done - state.skipped,
        state.skipped,
        state.interrupted,
        count,
        state.notices,
    )
    saver.save(force=True, aggregate_rows=result.aggregate)
    return result


class _Progress:
    """Records runs as they complete and reports them."""

    def __init__(
        self, plan: CampaignPlan, records: list[dict[str, Any]], progress: Progress | None, skipped: int
    ) -> None:
        self.plan, self.records, self.progress = plan, records, progress
        self.skipped = self.done = skipped
        self.interrupted = False
        self.notices: list[str] = []
        if progress is not None:
            progress(self.done, len(plan.tasks), {})

    def add(self, batch_records: list[dict[str, Any]]) -> bool:
        """Store a batch's records; True if one of them was interrupted."""
        stopped = False
        for record in batch_records:
            self.records[record["index"]] = record
            self.done += 1
            stopped |= record["status"] == RunStatus.INTERRUPTED
            if self.progress is not None:
                self.progress(self.done, len(self.plan.tasks), record)
        return stopped


def _execute(
    todo: list[RunTask], workers: int, scheduler: str | None, plan: CampaignPlan, state: _Progress, saver: _Saver
) -> bool:
    """Run ``todo``; True if the campaign was interrupted."""

    def store(batch_records: list[dict[str, Any]]) -> bool:
        stopped = state.add(batch_records)
        if not stopped:
            saver.save()
        return stopped

    if not todo:
        return False
    try:
        return execute_tasks(todo, workers, scheduler, plan.directory, store, state.notices)
    except SchedulerLost as lost:
        state.add(lost.records)
        raise


def execute_tasks(
    tasks: Sequence[RunTask],
    workers: int,
    scheduler: str | None,
    directory: Path,
    store: Callable[[list[dict[str, Any]]], bool],
    notices: list[str] | None = None,
    executor: DaskExecutor | None = None,
) -> bool:
    """Run ``tasks`` in this process or on Dask, handing each batch's records to ``store`` as they complete.

    Parameters
    ----------
    tasks : sequence of RunTask
    workers : int
        1 (and no ``scheduler``, no ``executor``): in this process, in task
        order; more: a `DaskExecutor` local cluster of this many workers.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:port``).
    directory : Path
        Where the runs write (the workers must see it; the local cluster's scratch files go there).
    store : callable
        ``store(records)`` after each batch (in process: each run); True asks to stop (an interrupted run).
        Records come in completion order; each names its task by ``index``.
    notices : list of str, optional
        What went wrong on the cluster and was repaired is appended here.
    executor : DaskExecutor, optional
        An open executor to run on (kept open, e.g. for several rounds of tasks); default: one opened
        for these tasks when ``workers > 1`` or ``scheduler``.

    Returns
    -------
    bool
        True if interrupted (Ctrl-C, SIGTERM, or ``store`` asked to stop); the runs of the open
        batches then end as ``interrupted`` and the records that come back are still stored.

    Raises
    ------
    SchedulerLost
        The scheduler went away; its ``records`` hold the runs whose files finished (not yet stored).
    """
    scope = f"{directory}#{uuid.uuid4().hex[:8]}"
    if executor is None and scheduler is None and workers == 1:
        with stop_on_signals() as stop:
            try:
                for task in tasks:
                    if stop.is_set() or store([execute_task(task, stop, scope)]):
                        return True
            except KeyboardInterrupt:  # raised by a progress callback or a handler of the caller's
                return True
            finally:
                clear_caches()
            return stop.is_set()
    with contextlib.ExitStack() as stack:
        stack.enter_context(sigterm_as_keyboard_interrupt())
        if executor is None:
            executor = stack.enter_context(DaskExecutor(workers, scheduler, directory))
        before = len(executor.notices)
        try:
            for batch_records in executor.run(batch_tasks(scope, tasks, executor.workers)):
                if store(batch_records):
                    raise KeyboardInterrupt  # a worker was interrupted: stop the others too
        except KeyboardInterrupt:
            with contextlib.suppress(KeyboardInterrupt):  # a second Ctrl-C stops waiting
                for batch_records in executor.drain(scope):
                    store(batch_records)
            return True
        finally:
            if notices is not None:
                notices.extend(executor.notices[before:])
    return False


@contextlib.contextmanager
def task_runner(
    workers: int = 1, scheduler: str | None = None, directory: Path = Path(".")
) -> Iterator[Callable[[Sequence[RunTask]], list[dict[str, Any]]]]:
    """``run(tasks) -> records`` (`run_tasks`) on one executor kept open for every call (rounds of tasks).

    In process for one worker and no scheduler; else a `DaskExecutor` (a
    local cluster of ``workers`` workers, or the scheduler at ``scheduler``)
    started on entry and closed on exit. ``directory``: where the runs write.
    """
    if scheduler is None and workers == 1:
        yield lambda tasks: run_tasks(tasks, 1, None, directory)
        return
    Path(directory).mkdir(parents=True, exist_ok=True)
    with DaskExecutor(workers, scheduler, directory) as executor:
        yield lambda tasks: run_tasks(tasks, workers, scheduler, directory, executor)


def run_tasks(
    tasks: Sequence[RunTask],
    workers: int = 1,
    scheduler: str | None = None,
    directory: Path = Path("."),
    executor: DaskExecutor | None = None,
) -> list[dict[str, Any]]:
    """Run these tasks (`execute_tasks`) and return their records in task order.

    A task not run (the execution was interrupted before it) keeps its
    ``pending`` record (`robctl.campaign.store.record_head`); an interrupted
    execution raises `KeyboardInterrupt` after the open runs have ended.
    Tasks must have distinct ``index`` values.
    """
    position = {task.index: i for i, task in enumerate(tasks)}
    if len(position) != len(tasks):
        raise ValueError("run_tasks: the tasks' indices are not distinct")
    records = [record_head(task) for task in tasks]

    def store(batch_records: list[dict[str, Any]]) -> bool:
        stopped = False
        for record in batch_records:
            records[position[record["index"]]] = record
            stopped |= record["status"] == RunStatus.INTERRUPTED
        return stopped

    if execute_tasks(tasks, workers, scheduler, directory, store, executor=executor):
        raise KeyboardInterrupt
    return records


class _Saver:
    """Writes ``campaign.json``, at most every `SAVE_EVERY_S` unless forced.

    A failed periodic write is retried at the next save (the previous file
    stays whole); a failed forced write raises `CampaignWriteError`.
    """

    def __init__(self, plan: CampaignPlan, records: list[dict[str, Any]]) -> None:
        self.plan, self.records, self.last = plan, records, -math.inf

    def save(self, force: bool = False, aggregate_rows: list[dict[str, Any]] | None = None) -> None:
        now = _time.monotonic()
        if not force and now - self.last < SAVE_EVERY_S:
            return
        self.last = now
        try:
            write_campaign(
                self.plan, self.records, aggregate_rows if aggregate_rows is not None else aggregate(self.records)
            )
        except CampaignWriteError:
            if force:
                raise


__all__ = ["Batch", "CampaignResult", "choose_workers", "execute_tasks", "run_campaign", "run_tasks", "task_runner"]
