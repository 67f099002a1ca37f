"""The CSV of a ``from_file`` trajectory (`robctl.trajectories`): reading and checking its samples.

Header ``t, <joint 1>, …, <joint n>``, then one row per sample; every error
is a `SpecError` on ``trajectory.file`` naming the file and its line.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .errors import SpecError
from .paths import check_input


def _file_error(path: Path, message: str, line: int | None = None) -> SpecError:
    """A `SpecError` on ``trajectory.file`` naming the CSV (and its 1-based line)."""
    where = f"{path}:{line}" if line is not None else str(path)
    return SpecError(f"{where}: {message}", path="trajectory.file")


def _read_rows(path: Path) -> list[list[str]]:
    """Non-blank rows of the CSV at ``path`` (a regular file of at most 64 MiB), header included."""
    check_input(path, "trajectory", key="trajectory.file")
    try:
        with path.open(newline="") as stream:
            return [row for row in csv.reader(stream) if row]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise _file_error(path, f"cannot read the trajectory file: {exc}") from None


def _parse_samples(rows: list[list[str]], n: int, path: Path) -> np.ndarray:
    """Data rows as a ``(N, 1 + n)`` array, each finite; errors name the CSV line."""
    samples = np.empty((len(rows), n + 1))
    for i, row in enumerate(rows):
        if len(row) != n + 1:
            raise _file_error(path, f"expected {n + 1} values (t and {n} joints), got {len(row)}", i + 2)
        try:
            samples[i] = [float(value) for value in row]
        except ValueError:
            raise _file_error(path, f"not a number in {row}", i + 2) from None
        if not np.all(np.isfinite(samples[i])):
            raise _file_error(path, "NaN or infinite value", i + 2)
    return samples


def read_trajectory_csv(path: Path, n: int, min_samples: int) -> tuple[np.ndarray, np.ndarray]:
    """Read a trajectory CSV: header ``t, <joint 1>, …, <joint n>``, then samples.

    Parameters
    ----------
    path : Path
        The CSV file.
    n : int
        Number of joints.
    min_samples : int
        Fewest samples accepted (the ``from_file`` spline's degree + 1).

    Returns
    -------
    t : ndarray, shape (N,)
        Sample times relative to the first row, s.
    q : ndarray, shape (N, n)
        Joint positions, rad.

    Raises
    ------
    SpecError
        With path ``trajectory.file``: unreadable file, wrong header or column
        count, non-numeric, NaN or infinite values, times not strictly
        increasing, fewer than ``min_samples`` samples.
    """
    rows = _read_rows(path)
    if not rows or rows[0][0].strip() != "t":
        raise _file_error(path, "the first row must be a header starting with the column t", 1)
    if len(rows[0]) != n + 1:
        raise _file_error(path, f"header has {len(rows[0]) - 1} joint columns, the robot has {n} joints", 1)
    samples = _parse_samples(rows[1:], n, path)
    if samples.shape[0] < min_samples:
        raise _file_error(path, f"need at least {min_samples} samples, got {samples.shape[0]}")
    bad = np.flatnonzero(np.diff(samples[:, 0]) <= 0.0)
    if bad.size:
        raise _file_error(path, "times must be strictly increasing", int(bad[0]) + 3)
    return samples[:, 0] - samples[0, 0], samples[:, 1:]
