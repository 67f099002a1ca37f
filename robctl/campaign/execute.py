"""Running campaign tasks: one run, a batch of runs, the per-process caches, stop requests.

These functions run wherever a task runs: in the client process
(``--workers 1``) or on a Dask worker. A task is plain data (`RunTask`); the
worker builds what it needs and keeps it for the next tasks of the same
campaign:

- the plant-independent parts of the experiment (robot, set, reference),
  cached by the hash of the spec sections they come from
  (`RunTask.shared_key`), so a worker builds them once per spec, not per task;
- the constructed controller, cached by its parameters and everything its
  context holds (nominal model, set, reference, sampling time, limits), and
  by thread (`robctl.campaign.reuse.ControllerCache`): each thread of a
  worker steps its own instances, and a controller is reused only once its
  ``reset()`` is verified to reproduce a fresh controller's first steps (a
  controller that fails is rebuilt for every run, with a warning in the
  run's record). So a cached controller runs exactly as a fresh one, and
  expensive offline constants (sampled β0…β3 of the r-α tracker) are
  computed once per worker thread, not per plant.

Both caches are scoped to one campaign execution (a long-lived worker reads
the spec's files again for the next campaign) and hold at most `CACHE_SIZE`
entries each (controllers: per thread).

A task owns its output path: a retried task (Dask reschedules a task whose
worker died) first takes over a finished run file of its own, else removes
its own leftovers (the dead attempt's ``.partial``) and runs again, so a
retry never writes a second copy. A stop request (`request_stop`, sent to
every worker by the client on Ctrl-C or SIGTERM) sets the campaign's
`robctl.interrupts.StopRequest`, which the simulator checks once per
sample: the running run ends as ``interrupted`` and the rest of its batch
is not run.
"""

from __future__ import annotations

import hashlib
import threading
import time as _time
from collections import OrderedDict
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import SpecError
from ..experiment import Experiment, SharedParts, build_experiment, build_shared
from ..interrupts import StopRequest
from ..runner import RunResult, run_controller
from ..spec import LoadedSpec, spec_from_data
from ..status import RunStatus
from .plan import RunTask
from .reuse import ControllerCache
from .store import finished_record, record_head, summary_metrics

TARGET_TASK_S = 0.5
"""Runs estimated shorter than this are batched into one Dask task up to this estimated cost, s."""
TASKS_PER_WORKER = 4
"""Batching keeps at least this many tasks per worker, so work stays balanced."""
CACHE_SIZE = 16
"""Built experiments kept per process, and controllers per thread (least recently used dropped)."""


@dataclass(frozen=True)
class Batch:
    """Runs of one campaign executed as one task, in order; ``campaign`` identifies stop requests."""

    campaign: str
    tasks: tuple[RunTask, ...]


def batch_tasks(campaign: str, tasks: Sequence[RunTask], workers: int) -> list[Batch]:
    """Consecutive tasks grouped so that each batch costs about `TARGET_TASK_S` (estimated).

    A run estimated longer is a batch of its own; the limit shrinks so that
    there are at least `TASKS_PER_WORKER` batches per worker.
    """
    total = sum(t.cost_s for t in tasks)
    limit = min(TARGET_TASK_S, total / (TASKS_PER_WORKER * max(1, workers)))
    batches: list[Batch] = []
    current: list[RunTask] = []
    cost = 0.0
    for task in tasks:
        if current and cost + task.cost_s > limit:
            batches.append(Batch(campaign, tuple(current)))
            current, cost = [], 0.0
        current.append(task)
        cost += task.cost_s
    if current:
        batches.append(Batch(campaign, tuple(current)))
    return batches


# -- stop requests -----------------------------------------------------------------

_STOP_LOCK = threading.Lock()
_STOPS: dict[str, StopRequest] = {}


def campaign_stop(campaign: str) -> StopRequest:
    """The `StopRequest` of ``campaign`` in this process (one per campaign execution)."""
    with _STOP_LOCK:
        return _STOPS.setdefault(campaign, StopRequest())


def request_stop(campaign: str) -> None:
    """Ask the runs of ``campaign`` in this process to end (they finish as ``interrupted``)."""
    campaign_stop(campaign).set("campaign stopped")


# -- running -----------------------------------------------------------------------


def execute_batch(batch: Batch) -> list[dict[str, Any]]:
    """Run a batch's tasks in order; records of the runs that ran (stops early on a stop request)."""
    records = []
    stop = campaign_stop(batch.campaign)
    for task in batch.tasks:
        if stop.is_set():
            break
        record = execute_task(task, stop, batch.campaign)
        records.append(record)
        if record["status"] == RunStatus.INTERRUPTED:
            break
    return records


def execute_task(task: RunTask, stop: StopRequest | None = None, scope: str = "") -> dict[str, Any]:
    """Run one campaign task; never raises for a failed run.

    Parameters
    ----------
    task : RunTask
    stop : StopRequest, optional
        Checked once per sample: once set, the run ends as ``interrupted``
        (without one, SIGINT and SIGTERM are caught during the simulation).
    scope : str
        Cached experiments and controllers are reused only within one scope
        (one campaign execution), so a file edited between two campaigns on a
        long-lived worker (a URDF) is read again.

    Returns
    -------
    dict
        The run's record: identity, ``status`` (``ok`` / ``diverged`` /
        ``interrupted`` / ``error``), ``error`` text, ``warning`` (why the
        controller was built afresh instead of reused, else ``""``),
        ``wall_time_s``, ``cpu_time_s`` (of the executing process, its
        other threads included) and the summary metrics (plain floats and
        lists).
    """
    start, cpu = _time.perf_counter(), _time.process_time()
    done = finished_record(task)
    if done is not None:  # a retry of a task whose run had finished: take it over, do not run it twice
        done["resumed"] = False
        return done
    record = record_head(task)
    try:
        _discard_leftovers(Path(task.path))
        result, warning = _run(task, stop, scope)
    except Exception as err:  # recorded, the campaign goes on
        message = "; ".join(err.errors) if isinstance(err, SpecError) else str(err)
        record.update(status=RunStatus.ERROR, error=f"{type(err).__name__}: {message}")
    else:
        record.update(
            status=result.status,
            file=str(result.path),
            reason=result.reason,
            warning=warning,
            metrics=summary_metrics(result.summary),
        )
        if result.status == RunStatus.ERROR:  # the run file could not be written (robctl.runner)
            record["error"] = result.reason
    record.update(wall_time_s=_time.perf_counter() - start, cpu_time_s=_time.process_time() - cpu)
    return record


def _discard_leftovers(path: Path) -> None:
    """Remove this task's own unfinished files (an earlier attempt that died), so a retry reuses its name."""
    path.with_name(path.name + ".partial").unlink(missing_ok=True)
    path.unlink(missing_ok=True)


def _run(task: RunTask, stop: StopRequest | None, scope: str) -> tuple[RunResult, str]:
    """The run of ``task`` and the warning of its record (``""``: none)."""
    loaded = spec_from_data(
        task.data, {}, task.filename, Path(task.base_dir) if task.base_dir else None, limits=task.limits
    )
    shared_key = f"{scope}:{task.shared_key}:{task.base_dir}"
    exp = build_experiment(loaded, shared=_cached(_EXPERIMENTS, shared_key, lambda: build_shared(loaded)))
    lease = _CONTROLLERS.lease(_controller_key(loaded, exp, shared_key), exp)
    return run_controller(exp, lease.controller, Path(task.path), None, stop), lease.warning


# -- caches ------------------------------------------------------------------------

_EXPERIMENTS: OrderedDict[str, SharedParts] = OrderedDict()
"""Plant-independent parts, shared by the threads of a process: they are only read (`robctl.campaign.reuse`)."""
_CONTROLLERS = ControllerCache(CACHE_SIZE)
_CACHE_LOCK = threading.Lock()


def _cached(cache: OrderedDict[str, Any], key: str, build: Callable[[], Any]) -> Any:
    """``cache[key]``, built on first use; at most `CACHE_SIZE` entries, least recently used dropped."""
    with _CACHE_LOCK:
        if key in cache:
            cache.move_to_end(key)
            return cache[key]
    value = build()
    with _CACHE_LOCK:
        cache[key] = value
        while len(cache) > CACHE_SIZE:
            cache.popitem(last=False)
    return value


def _controller_key(loaded: LoadedSpec, exp: Experiment, shared_key: str) -> str:
    """Hash of everything a controller is built from: its parameters and its context's contents.

    ``shared_key`` stands for the robot, set and reference (`SharedParts`).
    """
    digest = hashlib.sha256(shared_key.encode())
    digest.update(loaded.spec.controller.model_dump_json().encode())
    digest.update(loaded.spec.actuators.model_dump_json().encode())
    for part in _context_arrays(exp):
        digest.update(np.ascontiguousarray(part, dtype=float).tobytes())
    return digest.hexdigest()


def _context_arrays(exp: Experiment) -> list[np.ndarray]:
    """The arrays of `Experiment.controller_context` that vary between tasks sharing parts."""
    arrays = [exp.nominal.theta, exp.torque_limit, np.array([exp.dt])]
    if exp.nominal_motors is not None:
        arrays.append(exp.nominal_motors.vector())
    return arrays


def clear_caches() -> None:
    """Drop the cached experiments and controllers of this process."""
    with _CACHE_LOCK:
        _EXPERIMENTS.clear()
    _CONTROLLERS.clear()
