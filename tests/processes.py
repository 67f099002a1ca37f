"""Helpers of the fault tests that drive real robctl subprocesses: wait on events, not on sleeps."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

T = TypeVar("T")

#: Generous: the machine is shared; the wait ends as soon as the event happens.
DEADLINE_S = 300.0


def wait_for(event: Callable[[], T], what: str, proc=None, timeout: float = DEADLINE_S) -> T:
    """Poll ``event()`` until it returns a truthy value; fail naming ``what`` (or if ``proc`` exits first)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = event()
        if value:
            return value
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"the process exited ({proc.returncode}) before {what}")
        time.sleep(0.02)
    raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}")


def partial_rows(path: Path) -> int:
    """Rows of ``time`` flushed into a run file that another process is writing (0 if not readable yet).

    Opened without HDF5 file locking (the writer holds the lock); the writer
    flushes whole blocks, so a read between two flushes is consistent, and a
    read that races one is retried by the caller.
    """
    import h5py

    try:
        with h5py.File(path, "r", locking=False) as f:
            return int(f["time"].shape[0])
    except (OSError, KeyError):
        return 0
