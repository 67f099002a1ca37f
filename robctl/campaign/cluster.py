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
"""

from __future__ import annotations

import contextlib
import logging
import os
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
from ..errors import SpecError
from ..status import RunStatus
from .execute import Batch, execute_batch, request_stop
from .store import finished_record, record_head

STOP_GRACE_S = 30.0
"""How long a stopped campaign waits for the running runs to end as ``interrupted``, s."""
PROBE_PREFIX = ".robctl-probe-"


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

    def __init__(self, workers: int, scheduler: str | None, directory: Path) -> None:
        self.cluster: Any = None
        self.client: Any = None
        self.pending: dict[Any, Batch] = {}
        self.workers = workers
        self.scheduler = scheduler
        self.directory = Path(directory)
        self._settings = contextlib.ExitStack()  # the local cluster's Dask settings, until close()

    def __enter__(self) -> DaskExecutor:
        try:
            self.client = self._connect()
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
                raise SpecError(f"cannot reach the Dask scheduler at {self.scheduler}: {err}",
                                path="--scheduler") from None
        # no dashboard, so no use for the workers' statistical profiler (it samples the run's stack every 10 ms)
        # both for the cluster's lifetime: the nannies read them again to restart a worker that died
        method = worker_start_method()
        self._settings.enter_context(dask.config.set({"distributed.worker.profile.enabled": False,
                                                      "distributed.worker.multiprocessing-method": method}))
        if method == "fork":
            _FORKING_WORKERS.add(id(self))
        with _sigint_ignored(), warnings.catch_warnings():
            # the scheduler's HTTP server (unused: no dashboard) moves to a free port when 8787 is taken
            warnings.filterwarnings("ignore", message=r"(?s)Port \d+ is already in use")
            self.cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                        host="127.0.0.1", dashboard_address=None, silence_logs=logging.ERROR)
        return Client(self.cluster)

    def run(self, batches: Sequence[Batch]) -> Iterator[list[dict[str, Any]]]:
        """Submit every batch; yield each batch's records as it completes."""
        from distributed import as_completed

        tag = uuid.uuid4().hex[:8]
        self.pending = {self.client.submit(execute_batch, b, pure=False, key=f"robctl-run-{tag}-{i}"): b
                        for i, b in enumerate(batches)}
        for future in as_completed(list(self.pending)):
            batch = self.pending.pop(future, None)
            if batch is not None:
                yield _batch_records(future, batch)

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
        raise SpecError(f"worker(s) {', '.join(sorted(blind))} cannot read and write {directory}: workers write "
                        "the run files into the campaign directory, so it must be on a filesystem they share "
                        "with this machine, at the same path (see docs/cluster.md)", path="--scheduler")
    other = [f"{addr} (robctl {a['version']})" for addr, a in answers.items() if a["version"] != __version__]
    if other:
        raise SpecError(f"worker(s) {', '.join(sorted(other))} run another robctl than this one ({__version__}): "
                        "start the workers with the same environment (see docs/cluster.md)", path="--scheduler")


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
