"""Built controllers reused across the runs of a campaign: one per thread, their ``reset()`` verified.

A campaign worker builds a controller once and runs it on every plant that
shares its context (`robctl.campaign.execute`), so its offline constants
(the r-α tracker's sampled β0…β3) are computed once per worker. Two things
make that safe:

- **One controller per thread.** A controller holds per-run state and its
  own Pinocchio ``Data`` workspace (Pinocchio's practice: one ``Data`` per
  thread, `pinocchio.ModelPool`). The cache is keyed by thread as well, so
  on a Dask worker with several threads each thread steps its own
  instance; two runs never step one controller at once. (The other cached
  objects, `robctl.experiment.SharedParts` — robot model, uncertainty set,
  trajectory — are only read: every `robctl.robots.Dynamics`, with its
  ``Data``, is built per run or per controller.)
- **A verified reset.** Reuse relies on ``reset()`` forgetting the last run.
  A newly built controller is checked once, before its first run: reset,
  `robctl.contract.run_log`'s steps on the run's own experiment, reset
  again, the same steps — the two logs must be equal (else its first run
  would already carry the check's state). On its first reuse, after a whole
  run, the same steps must reproduce the fresh controller's log. A
  controller that fails either check (say, a plugin whose ``reset()``
  forgets an integrator) is rebuilt for every run of the campaign in this
  process, and the run where that was found carries a warning
  (`Lease.warning`, the run record's ``warning``). Results are then those of
  fresh controllers whatever the number of workers or threads.

A check's verdict is kept per process and controller key, so it runs once
per worker, not once per thread or per run.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..controllers import Controller
from ..experiment import Experiment

Log = list[dict[str, np.ndarray]]


@dataclass
class _Entry:
    """A cached controller and, until its reuse is verified, the log of its first steps when fresh."""

    controller: Controller
    fresh: Log | None  # None once verified (or built after its key was verified)


@dataclass(frozen=True)
class Lease:
    """A controller for one run, and the warning to record with that run (``""``: none)."""

    controller: Controller
    warning: str = ""


_VERIFIED = ""
"""Verdict of a key whose reuse was verified (a failed one holds the reason)."""


class ControllerCache:
    """Built controllers per thread and key, at most ``size`` per thread (least recently used dropped).

    Parameters
    ----------
    size : int
        Controllers kept per thread.
    """

    def __init__(self, size: int) -> None:
        self.size = size
        self._lock = threading.Lock()
        self._threads: dict[int, OrderedDict[str, _Entry]] = {}
        self._verdicts: OrderedDict[str, str] = OrderedDict()

    def lease(self, key: str, exp: Experiment) -> Lease:
        """The controller of ``key`` for a run of ``exp`` in the calling thread (controller 0 of ``exp``).

        Parameters
        ----------
        key : str
            Stands for everything the controller is built from: its
            parameters and its context's contents (nominal model, set,
            reference, sampling time, limits).
        exp : Experiment
            The run's experiment: builds the controller, and its reference
            drives the reset check's steps.

        Returns
        -------
        Lease
            A controller no other thread steps, and the warning for this
            run's record when the reset check failed here (``""`` otherwise,
            also for the later runs that get a fresh controller for it).
        """
        with self._lock:
            verdict = self._verdicts.get(key)
            entries = self._entries()
            entry = entries.get(key)
            if entry is not None:
                entries.move_to_end(key)
        if verdict:  # known to reset incompletely: a fresh controller per run
            return Lease(exp.make_controller(0))
        if entry is None:
            controller = exp.make_controller(0)
            fresh = None
            if verdict is None:
                fresh, problem = _checked(controller, exp, None)
                if problem:
                    return Lease(exp.make_controller(0), self._fail(key, controller, problem))
            self._store(key, _Entry(controller, fresh))
            return Lease(controller)
        if verdict is None and entry.fresh is not None:  # first reuse, after a whole run
            _, problem = _checked(entry.controller, exp, entry.fresh)
            if problem:
                return Lease(exp.make_controller(0), self._fail(key, entry.controller, problem))
            self._decide(key, _VERIFIED)
            entry.fresh = None
        return Lease(entry.controller)

    def clear(self) -> None:
        """Forget every controller and verdict."""
        with self._lock:
            self._threads.clear()
            self._verdicts.clear()

    # -- internals -----------------------------------------------------------------

    def _entries(self) -> OrderedDict[str, _Entry]:
        """The calling thread's controllers (lock held); the caches of threads that ended are dropped."""
        ident = threading.get_ident()  # a new thread may get an ended one's ident: it then inherits its cache
        entries = self._threads.get(ident)
        if entries is None:
            alive = {t.ident for t in threading.enumerate()}
            for gone in [i for i in self._threads if i not in alive]:
                del self._threads[gone]
            entries = self._threads[ident] = OrderedDict()
        return entries

    def _store(self, key: str, entry: _Entry) -> None:
        with self._lock:
            entries = self._entries()
            entries[key] = entry
            while len(entries) > self.size:
                entries.popitem(last=False)

    def _decide(self, key: str, verdict: str) -> None:
        with self._lock:
            self._verdicts[key] = verdict
            self._verdicts.move_to_end(key)
            while len(self._verdicts) > 4 * self.size:
                self._verdicts.popitem(last=False)

    def _fail(self, key: str, controller: Controller, problem: str) -> str:
        """Record that ``key``'s controller resets incompletely; drop it everywhere; the run's warning."""
        self._decide(key, problem)
        with self._lock:
            for entries in self._threads.values():
                entries.pop(key, None)
        return reset_warning(controller, problem)


def reset_warning(controller: Controller, problem: str) -> str:
    """The warning recorded when ``controller`` is rebuilt per run because its reset keeps state."""
    params: Any = controller.params
    kind = getattr(params, "kind", type(controller).__name__)
    return (
        f"controller {params.display_name!r} ({kind}): {problem}; it is rebuilt for every run instead of "
        f"reused, so the results are those of fresh controllers, at the cost of a construction per run "
        f"(`robctl check-controller {kind}` runs the contract's reset check)"
    )


def _checked(controller: Controller, exp: Experiment, fresh: Log | None) -> tuple[Log, str]:
    """The log of ``controller``'s first steps and how it differs from ``fresh`` (``""``: equal).

    Without ``fresh`` (a new controller), the steps are made twice and the
    second log compared with the first. A controller that raises during the
    check's steps fails it (its runs then get fresh controllers, and a run
    that raises is recorded as such).
    """
    try:
        log = _first_steps(controller, exp)
        if fresh is None:
            fresh, log = log, _first_steps(controller, exp)
    except Exception as err:  # noqa: BLE001  (any error of the controller's: the check failed, the run goes on)
        return [], f"the reset check's steps raised {type(err).__name__}: {err}"
    return fresh, _difference(fresh, log)


def _first_steps(controller: Controller, exp: Experiment) -> Log:
    """``reset()``, then the contract's steps on ``exp`` (`robctl.contract.run_log`): command and signals."""
    from ..contract import run_log  # the contract module builds its own experiments: imported when needed

    return run_log(controller, exp)


def _difference(expected: Log, got: Log) -> str:
    """Where the log ``got`` first differs from a fresh controller's (``""``: equal, NaN equal to NaN)."""
    for k, (a, b) in enumerate(zip(expected, got)):
        for name in a:
            if name not in b or not np.array_equal(a[name], b[name], equal_nan=True):
                return f"reset() does not reproduce a fresh controller's first steps ({name} differs at step {k})"
    return ""
