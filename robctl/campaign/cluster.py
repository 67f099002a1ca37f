"""Campaign execution on dask.distributed: a local cluster or an existing scheduler.

`DaskExecutor` starts the cluster once per campaign (a `LocalCluster` of
single-threaded worker processes, or a `Client` of ``--scheduler``), checks
the workers, submits `Batch` tasks (`batch_tasks`) and yields their records.
Workers write the run files themselves, into the campaign directory: they
must see it. Before anything runs, each worker is asked to read a probe file
the client wrote there and to create one the client then reads; a worker
that cannot (no shared filesystem), or runs another robctl version, is
refused with a `SpecError` naming it (see docs/cluster.md). Run files are
never shipped back through Dask.

On Linux the local cluster forks its workers from this process
(`worker_start_method`): a forked worker already has robctl, numpy and
Pinocchio imported, so the cluster is up in about 0.15 s instead of the
1.5-2 s that spawned workers spend importing everything again (measured with
`benchmarks/campaign_scaling.py`). Dask's own setting
``distributed.worker.multiprocessing-method``, where the user set it, wins.

Ctrl-C: the local workers run with SIGINT ignored (a Ctrl-C in the
terminal reaches the whole process group, and must stop the campaign, not
kill the workers with a traceback each) and SIGTERM at its default: spawned
workers inherit that from `_sigint_ignored`, forked ones (a restarted one
included) get it from `_reset_worker_signals` right after the fork.
`DaskExecutor.drain` sends the stop request to every worker (`robctl.campaign.execute.request_stop`): each open
run ends between two samples as ``interrupted``, queued batches return
without running, and their records are collected within `STOP_GRACE_S`.

Faults:

- Losing the scheduler (``--scheduler`` killed, or its machine gone) ends
  the execution with `SchedulerLost` (a `robctl.errors.FaultError`: exit 1,
  one line): the runs whose files finished keep their ``ok`` records (read
  back from the files, `robctl.campaign.store.finished_record`), the others
  stay ``pending`` for ``--resume``. Dask's own log lines and tracebacks
  about the lost connection are silenced while the executor is open
  (`_quiet_dask_logs`).
- A stalled worker (SIGSTOPped, swapping, hung in a system call) stops
  sending heartbeats; after Dask's ``distributed.scheduler.worker-ttl``
  (robctl's default `STALL_TIMEOUT_S` for the local cluster, a user's own
  Dask setting wins) the scheduler restarts or removes it and its tasks are
  rerun elsewhere. The scheduler's ``worker-ttl-timed-out`` event reaches
  the client, which reports it (`DaskExecutor.notices`).
- The local cluster's scratch files (``dask-scratch-space``, its lock files)
  go inside the campaign directory, in `SCRATCH_DIR`, removed at the end.
"""

from __future__ import annotations

import contextlib
import logging
import os
import shutil
import signal
import socket
import sys
import threading
import time as _time
import uuid
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from .. import __version__
from ..errors import FaultError, SpecError
from ..status import RunStatus
from .execute import Batch, execute_batch, request_stop
from .store import finished_record, record_head

STOP_GRACE_S = 30.0
"""How long a stopped campaign waits for the running runs to end as ``interrupted``, s."""
PROBE_PREFIX = ".robctl-probe-"
STALL_TIMEOUT_S = 60.0
"""A local worker without a heartbeat for this long is restarted and its task rerun, s (Dask's worker-ttl)."""
SCRATCH_DIR = ".dask-scratch"
"""Folder of the campaign directory holding the local cluster's scratch files (removed when it closes)."""
WORKER_TTL_KEY = "distributed.scheduler.worker-ttl"
FDS_BASE, FDS_PER_WORKER = 48, 12
"""Open files a local cluster needs in this process: about 40 + 8 per worker measured (ulimit -n), with a margin."""


class SchedulerLost(FaultError):
    """The Dask scheduler went away mid-campaign (exit code 1).

    Attributes
    ----------
    records : list of dict
        Records of the runs of the unfinished batches whose files finished
        (read back from the files); the other runs stay ``pending``.
    """

    def __init__(self, message: str, records: list[dict[str, Any]] | None = None) -> None:
        super().__init__(message)
        self.records = records or []


class DaskExecutor:
    """One Dask client (and local cluster) for one campaign execution.

    Parameters
    ----------
    workers : int
        Worker processes of the local cluster (ignored with ``scheduler``).
    scheduler : str, optional
        Address of a running scheduler, ``tcp://host:port``.
    directory : Path
        The campaign directory the workers must see.
    """

    def __init__(
        self, workers: int, scheduler: str | None, directory: Path, stall_timeout_s: float | None = None
    ) -> None:
        self.cluster: Any = None
        self.client: Any = None
        self.pending: dict[Any, Batch] = {}
        self.workers = workers
        self.scheduler = scheduler
        self.directory = Path(directory)
        self.stall_timeout_s = stall_timeout_s
        self.notices: list[str] = []
        """What went wrong on the cluster and was repaired (a stalled worker restarted), one line each."""
        self._settings = contextlib.ExitStack()  # the local cluster's Dask settings, until close()

    def __enter__(self) -> DaskExecutor:
        import distributed  # noqa: F401  (its loggers exist, with their levels, before they are silenced)

        try:
            self._settings.enter_context(_quiet_dask_logs())
            self.client = self._connect()
            with contextlib.suppress(Exception):
                self.client.subscribe_topic("scheduler", self._scheduler_event)
            check_workers(self.client, self.directory, self.scheduler or "the local cluster")
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _connect(self) -> Any:
        import dask
        from distributed import Client, LocalCluster

        if self.scheduler is not None:
            try:
                return Client(self.scheduler)  # timeout: Dask's distributed.comm.timeouts.connect
            except (OSError, ValueError) as err:  # unreachable (TimeoutError is an OSError) or a bad address
                raise SpecError(
                    f"cannot reach the Dask scheduler at {self.scheduler}: {err}", path="--scheduler"
                ) from None
        check_open_files(self.workers)
        # no dashboard, so no use for the workers' statistical profiler (it samples the run's stack every 10 ms)
        # both for the cluster's lifetime: the nannies read them again to restart a worker that died
        method = worker_start_method()
        scratch = self.directory / SCRATCH_DIR
        self._settings.callback(shutil.rmtree, scratch, ignore_errors=True)
        self._settings.enter_context(
            dask.config.set(
                {
                    "distributed.worker.profile.enabled": False,
                    "distributed.worker.multiprocessing-method": method,
                    "temporary-directory": str(scratch),
                    WORKER_TTL_KEY: worker_ttl(self.stall_timeout_s),
                }
            )
        )
        if method == "fork":
            _FORKING_WORKERS.add(id(self))
        with _sigint_ignored(), warnings.catch_warnings():
            # the scheduler's HTTP server (unused: no dashboard) moves to a free port when 8787 is taken
            warnings.filterwarnings("ignore", message=r"(?s)Port \d+ is already in use")
            self.cluster = LocalCluster(
                n_workers=self.workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
                silence_logs=logging.ERROR,
                local_directory=str(scratch),
            )
        return Client(self.cluster)

    def run(self, batches: Sequence[Batch]) -> Iterator[list[dict[str, Any]]]:
        """Submit every batch; yield each batch's records as it completes."""
        from distributed import as_completed

        tag = uuid.uuid4().hex[:8]
        self.pending = {
            self.client.submit(execute_batch, b, pure=False, key=f"robctl-run-{tag}-{i}"): b
            for i, b in enumerate(batches)
        }
        for future in as_completed(list(self.pending)):
            batch = self.pending.pop(future, None)
            if batch is None:
                continue
            if self._scheduler_lost(future):
                self.pending[future] = batch
                raise self._lost()
            yield _batch_records(future, batch)

    def _scheduler_lost(self, future: Any) -> bool:
        """True if ``future`` ended because the client lost its scheduler (not because its task failed)."""
        if self.client is None or future.status != "cancelled":
            return False
        if getattr(self.client, "status", "running") != "running":
            return True
        try:
            future.result(timeout=0)
        except Exception as err:  # FutureCancelledError(reason="scheduler-connection-lost")
            return "connection-lost" in str(err)
        return False

    def _lost(self) -> SchedulerLost:
        """`SchedulerLost` with the records of the pending runs whose files finished (the rest stay pending)."""
        records = []
        for batch in self.pending.values():
            for task in batch.tasks:
                record = finished_record(task)
                if record is not None:
                    record["resumed"] = False
                    records.append(record)
        self.pending = {}
        where = f"the Dask scheduler at {self.scheduler}" if self.scheduler else "the local Dask scheduler"
        return SchedulerLost(
            f"lost {where} mid-campaign: finished runs are kept in {self.directory}; "
            f"continue with --resume {self.directory} once a scheduler is back",
            records,
        )

    def _scheduler_event(self, event: Any) -> None:
        """Client side of the scheduler's events: a worker restarted for missing heartbeats is reported."""
        with contextlib.suppress(Exception):
            _, message = event
            if isinstance(message, dict) and message.get("action") == "worker-ttl-timed-out":
                workers = ", ".join(str(w) for w in message.get("workers", []))
                self.notices.append(
                    f"worker {workers} sent no heartbeat for {float(message.get('ttl', 0)):.0f} s "
                    "(stalled): restarted, its runs are rerun on the other workers"
                )

    def drain(self, campaign: str) -> Iterator[list[dict[str, Any]]]:
        """After an interrupt: stop every worker's runs of ``campaign``, yield the records that come back."""
        from distributed import wait

        if not self.pending:
            return
        with contextlib.suppress(Exception):
            self.client.run(request_stop, campaign)
        with contextlib.suppress(Exception):
            wait(list(self.pending), timeout=STOP_GRACE_S)
        for future, batch in list(self.pending.items()):
            if future.done():
                del self.pending[future]
                yield _batch_records(future, batch)

    def close(self) -> None:
        """Cancel what is left, close the client and the local cluster (quietly)."""
        with contextlib.suppress(Exception):
            if self.pending and self.client is not None:
                self.client.cancel(list(self.pending))
        self.pending = {}
        for closable in (self.client, self.cluster):
            if closable is not None:
                with contextlib.suppress(Exception):
                    closable.close()
        _FORKING_WORKERS.discard(id(self))
        self._settings.close()
        self.client = self.cluster = None


def _batch_records(future: Any, batch: Batch) -> list[dict[str, Any]]:
    """A finished batch's records; if it failed as a whole (e.g. its workers kept dying), one per task."""
    try:
        return future.result()
    except Exception as err:  # the task could not run: record each run (a finished file still counts)
        records = []
        for task in batch.tasks:
            record = finished_record(task)
            if record is None:
                record = record_head(task)
                record.update(status=RunStatus.ERROR, error=f"{type(err).__name__}: {err}")
            else:
                record["resumed"] = False
            records.append(record)
        return records


def check_open_files(workers: int) -> None:
    """Make room for a local cluster's sockets and pipes under the open-file limit (``ulimit -n``).

    The soft limit is raised towards the hard one where it is too low (any
    process may); past the hard limit the cluster is not started.

    Raises
    ------
    FaultError
        The hard limit is below what ``workers`` local workers need
        (`FDS_BASE` + `FDS_PER_WORKER` per worker).
    """
    try:
        import resource
    except ImportError:  # not on this platform (Windows)
        return
    need = FDS_BASE + FDS_PER_WORKER * workers
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    if soft == resource.RLIM_INFINITY or soft >= need:
        return
    if hard == resource.RLIM_INFINITY or hard >= need:
        with contextlib.suppress(ValueError, OSError):
            resource.setrlimit(
                resource.RLIMIT_NOFILE, (need if hard == resource.RLIM_INFINITY else min(hard, max(need, 1024)), hard)
            )
            return
    raise FaultError(
        f"the open-file limit (ulimit -n {soft}) is too low for a local Dask cluster of {workers} "
        f"workers, which needs about {need} open files: raise it (ulimit -n 1024) or use --workers 1"
    )


def worker_ttl(stall_timeout_s: float | None) -> str:
    """Dask's ``worker-ttl`` for the local cluster: `stall_timeout_s`, else the user's Dask setting, else 60 s.

    Dask's own default (5 minutes) would leave a stalled worker's runs
    waiting that long; a user's setting (a Dask config file or
    ``DASK_DISTRIBUTED__SCHEDULER__WORKER_TTL=10s``) wins over robctl's
    default. With ``--scheduler``, the scheduler's own setting applies.
    """
    import dask
    import dask.config

    if stall_timeout_s is not None:
        return f"{float(stall_timeout_s)}s"
    users = dask.config.get(WORKER_TTL_KEY, None, config=dask.config.collect())
    return str(users) if users is not None else f"{STALL_TIMEOUT_S:g}s"


@contextlib.contextmanager
def _quiet_dask_logs() -> Iterator[None]:
    """Dask's, tornado's and asyncio's loggers silenced (lost-connection tracebacks), restored afterwards."""
    names = [name for name in logging.root.manager.loggerDict if name.split(".")[0] in ("distributed", "tornado")]
    loggers = [logging.getLogger(name) for name in {"distributed", "tornado", "asyncio", *names}]
    levels = [logger.level for logger in loggers]
    for logger in loggers:
        logger.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for logger, level in zip(loggers, levels):
            logger.setLevel(level)


def worker_start_method() -> str:
    """How the local cluster starts its worker processes (a `multiprocessing` start method).

    The user's own Dask setting ``distributed.worker.multiprocessing-method``
    (a Dask config file or ``DASK_DISTRIBUTED__WORKER__MULTIPROCESSING_METHOD``)
    if there is one; else ``fork`` on Linux, where forking a process that
    holds only Dask's threads and idle BLAS threads is safe (Dask supports
    it), and Dask's default ``spawn`` elsewhere (macOS's system libraries
    are not fork-safe).
    """
    import dask
    import dask.config

    key = "distributed.worker.multiprocessing-method"
    users = dask.config.get(key, None, config=dask.config.collect())
    if users is not None:
        return str(users)
    if sys.platform.startswith("linux"):
        return "fork"
    return str(dask.config.get(key))


_FORKING_WORKERS: set[int] = set()
"""Ids of the open `DaskExecutor`s with a local cluster: their nannies fork workers from this process."""


def _reset_worker_signals() -> None:
    """In a process just forked while a local cluster is open: a worker's signals (SIGINT ignored, SIGTERM default).

    Registered with `os.register_at_fork`; the forked copy would otherwise
    keep the client's handlers (`robctl.interrupts`), and SIGTERM would not
    end it.
    """
    if _FORKING_WORKERS:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


os.register_at_fork(after_in_child=_reset_worker_signals)


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored while worker processes are started, so that they inherit it (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


# -- worker checks -----------------------------------------------------------------


def check_workers(client: Any, directory: Path, where: str) -> None:
    """Refuse workers that cannot write run files into ``directory`` or run another robctl.

    Workers with several threads are accepted: each thread builds and steps
    its own controllers (`robctl.campaign.reuse`), and what the threads share
    is only read.

    Raises
    ------
    SpecError
        No workers, a worker without the campaign directory (no shared
        filesystem), or a robctl version other than the client's.
    """
    runs = Path(directory) / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    token = uuid.uuid4().hex
    probe = runs / f"{PROBE_PREFIX}{token}"
    probe.write_text(token)
    try:
        answers = client.run(probe_worker, str(probe), token)
        written = {addr: Path(a["wrote"]).exists() for addr, a in answers.items() if a.get("wrote")}
    finally:
        for path in [probe, *runs.glob(f"{PROBE_PREFIX}{token}.*")]:
            path.unlink(missing_ok=True)
    if not answers:
        raise SpecError(f"{where} has no workers", path="--scheduler")
    blind = [f"{addr} ({a['host']})" for addr, a in answers.items() if not a["sees"] or not written.get(addr)]
    if blind:
        raise SpecError(
            f"worker(s) {', '.join(sorted(blind))} cannot read and write {directory}: workers write "
            "the run files into the campaign directory, so it must be on a filesystem they share "
            "with this machine, at the same path (see docs/cluster.md)",
            path="--scheduler",
        )
    other = [f"{addr} (robctl {a['version']})" for addr, a in answers.items() if a["version"] != __version__]
    if other:
        raise SpecError(
            f"worker(s) {', '.join(sorted(other))} run another robctl than this one ({__version__}): "
            "start the workers with the same environment (see docs/cluster.md)",
            path="--scheduler",
        )


def probe_worker(path: str, token: str) -> dict[str, Any]:
    """On a worker: does it see the client's probe file, can it create one beside it, which robctl is it."""
    probe = Path(path)
    answer: dict[str, Any] = {"host": socket.gethostname(), "version": __version__, "sees": False, "wrote": ""}
    try:
        answer["sees"] = probe.read_text() == token
        mine = probe.with_name(f"{probe.name}.{os.getpid()}.{_time.monotonic_ns()}")
        mine.write_text(token)
        answer["wrote"] = str(mine)
    except OSError:
        pass
    return answer
