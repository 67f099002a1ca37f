"""How a run ended: `RunStatus` (``ok`` / ``diverged`` / ``interrupted`` / ``error``).

A `RunStatus` is a `str`: it equals, hashes, prints and serialises as its
plain value, so the HDF5 ``status`` attribute, ``--json`` output and
``campaign.json`` hold the same strings as before, and a status read back
from a file (a plain `str`) compares equal to the member
(``attrs["status"] == RunStatus.OK``). A campaign record that has not run yet
has the status `PENDING`, which is not a run's status.
"""

from __future__ import annotations

from enum import Enum

__all__ = ["FAILED", "FINISHED", "PENDING", "RunStatus", "status_color"]


class RunStatus(str, Enum):
    """How a run ended.

    Attributes
    ----------
    OK : the run reached the end of the simulated horizon.
    DIVERGED : the closed loop lost tracking or went non-finite (a result, not an error).
    INTERRUPTED : a signal (SIGINT, SIGTERM) stopped it; the file holds the rows so far.
    ERROR : the run could not be completed or its file not written (``reason`` says why).
    """

    OK = "ok"
    DIVERGED = "diverged"
    INTERRUPTED = "interrupted"
    ERROR = "error"

    __str__ = str.__str__  # "ok", not "RunStatus.OK", in messages and f-strings
    __format__ = str.__format__


FAILED = (RunStatus.ERROR, RunStatus.INTERRUPTED)
"""Statuses counted as failed in campaign statistics (neither a result nor a divergence)."""

FINISHED = (RunStatus.OK, RunStatus.DIVERGED)
"""Statuses that are results: rerunning the same run spec reproduces them (a resume keeps such files)."""

PENDING = "pending"
"""The status of a campaign record that has not run (`robctl.campaign.store`), never of a run file."""

_COLORS = {RunStatus.OK: "green", RunStatus.DIVERGED: "red", RunStatus.INTERRUPTED: "yellow", RunStatus.ERROR: "red"}


def status_color(status: str) -> str:
    """The rich colour a status is shown in (green, red, yellow; white for an unknown status)."""
    return _COLORS.get(status, "white")  # type: ignore[call-overload]
