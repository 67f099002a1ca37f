"""Ingest of measured logs: window, finiteness, time order, segments at gaps, resampling (DESIGN.md "Real logs").

Every reader (`robctl.identification.readers`) hands a `Log` (columns already
matched to the robot's joints by name) to `ingest`, which applies one rule
set to run files, CSV and bags alike and returns uniform segments
(`RawData`) for the zero-phase filter of `robctl.identification.data`. Options:
`robctl.identification.spec.DataOptions`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from itertools import pairwise
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import SpecError
from .spec import GAP_STEPS, DataOptions

UNIFORM_RTOL = 1e-6
"""Stamps whose steps all lie within ``UNIFORM_RTOL·dt + 1e-12`` s of dt are uniform (used as read)."""
_DEFAULT_DATA = DataOptions()


@dataclass(frozen=True)
class RawData:
    """One uniformly sampled stretch of data: t (N,) s, q (N, n) rad, τ (N, n) N·m.

    ``step`` is the grid step (s) of a resampled segment; None for stamps
    used as read, whose step is ``t[1] - t[0]``.
    """

    path: Path
    sha256: str
    t: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    step: float | None = None

    @property
    def dt(self) -> float:
        """Sampling time, s."""
        return float(self.t[1] - self.t[0]) if self.step is None else self.step


@dataclass(frozen=True)
class Log:
    """One data file as read, columns matched to the robot's joints by name, before ingest.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Stamps, s (the file's own time axis).
    q, tau : ndarray, shape (N, n)
        Position (rad) and torque (N·m), in the robot's joint order.
    where : callable
        Sample index → where it is in the file (``line 12``, ``sample 57``, ``message 3``).
    q_names, tau_names : list of str
        Per joint, how the file names its position and torque (for messages).
    notes, warnings : list of str
        What the reader did (ignored columns; receive-time stamps).
    skipped_messages : int
        Bag messages without all the robot's joints.
    checked_finite : bool
        The reader already refused non-finite values (run files, naming the file's own sample).
    """

    path: Path
    sha256: str
    t: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    where: Callable[[int], str]
    q_names: list[str]
    tau_names: list[str]
    notes: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    skipped_messages: int = 0
    checked_finite: bool = False


@dataclass(frozen=True)
class IngestedFile:
    """A file after ingest: uniform segments (`RawData`) and what was done (``info``, JSON-ready)."""

    path: Path
    sha256: str
    segments: list[RawData]
    info: dict[str, Any]


def _nonfinite_error(log: Log, k: int) -> SpecError:
    """The error naming sample ``k``'s first non-finite value: file, sample, column or joint."""
    if not np.isfinite(log.t[k]):
        label, value = "time", log.t[k]
    else:
        bad_q, bad_tau = ~np.isfinite(log.q[k]), ~np.isfinite(log.tau[k])
        j = int(np.flatnonzero(bad_q)[0] if bad_q.any() else np.flatnonzero(bad_tau)[0])
        label, value = (log.q_names[j], log.q[k, j]) if bad_q.any() else (log.tau_names[j], log.tau[k, j])
    at = f" (t = {log.t[k]:g} s)" if np.isfinite(log.t[k]) else ""
    return SpecError(
        f"{log.path}: non-finite value {value} in {label} at {log.where(k)}{at}; identification "
        "needs finite data (or --drop-nonfinite: such samples are dropped, leaving a gap)"
    )


def ingest(log: Log, data: DataOptions | None = None) -> IngestedFile:
    """Window, finiteness, time order, segments at gaps, resampling (module docstring, steps 2–5).

    Returns
    -------
    IngestedFile
        Uniform segments and ``info``: ``stamps`` (``median_step_s``,
        ``p99_step_s``, ``max_step_s``, ``nominal_rate_hz``,
        ``resampled_segments``), ``segments`` (``start_s``, ``end_s``,
        ``raw_samples``), ``duplicates``, ``dropped_nonfinite``,
        ``window_s``, ``skipped_messages``, ``notes``, ``warnings``.

    Raises
    ------
    SpecError
        A non-finite value (without ``drop_nonfinite``), time going
        backwards, fewer than 3 samples left.
    """
    data = data or _DEFAULT_DATA
    t, path = log.t, log.path
    finite_t = np.isfinite(t)
    ok = finite_t.copy()
    if data.window is not None:
        ok &= (t >= data.window[0]) & (t <= data.window[1])
    bad = ~finite_t | (ok & ~(np.isfinite(log.q).all(axis=1) & np.isfinite(log.tau).all(axis=1)))
    if bad.any() and not data.drop_nonfinite:
        raise _nonfinite_error(log, int(np.flatnonzero(bad)[0]))
    ok &= ~bad
    idx = np.flatnonzero(ok)
    if idx.size and data.window is None and not bad.any():
        idx = None  # every sample kept, in file order
    kept = t if idx is None else t[idx]
    if kept.size < 3:
        raise SpecError(
            f"{path}: too few samples ({kept.size})"
            + (f" in the window {data.window[0]:g}:{data.window[1]:g} s" if data.window else "")
        )
    steps = np.diff(kept)
    back = np.flatnonzero(steps < 0)
    if back.size:
        k = int(back[0] + 1) if idx is None else int(idx[back[0] + 1])
        before = int(back[0]) if idx is None else int(idx[back[0]])
        raise SpecError(
            f"{path}: time goes backwards at {log.where(k)}: t = {t[k]:.9g} s after "
            f"{t[before]:.9g} s ({log.where(before)}); sort the log or crop it with --window"
        )
    dup = np.flatnonzero(steps == 0) + 1
    if dup.size:
        idx = np.delete(np.arange(t.size) if idx is None else idx, dup)
        kept = t[idx]
        steps = np.diff(kept)
    dropped = np.cumsum(bad)
    cut = np.zeros(steps.size, dtype=bool) if idx is None else dropped[idx[1:]] != dropped[idx[:-1]]
    inner = steps[~cut] if (~cut).any() else steps
    dt = 1.0 / data.rate_hz if data.rate_hz is not None else float(np.median(inner))
    max_gap = data.max_gap_s if data.max_gap_s is not None else GAP_STEPS * dt
    cut |= steps > max_gap
    bounds = np.r_[0, np.flatnonzero(cut) + 1, kept.size]
    segments, rows = [], []
    for a, b in pairwise(bounds):
        take = slice(a, b) if idx is None else idx[a:b]
        whole = idx is None and a == 0 and b == kept.size
        ts = kept[a:b]
        q, tau = (log.q, log.tau) if whole else (log.q[take], log.tau[take])
        seg_steps = np.diff(ts)
        uniform = bool(np.all(np.abs(seg_steps - dt) <= UNIFORM_RTOL * dt + 1e-12))
        if ts.size >= 4 and not uniform:
            ts, q, tau, step = *resample_segment(ts, q, tau, dt), dt
        else:
            step = None
        rows.append(
            {
                "start_s": float(kept[a]),
                "end_s": float(kept[b - 1]),
                "raw_samples": int(b - a),
                "resampled": step is not None,
            }
        )
        segments.append(RawData(path, log.sha256, ts, q, tau, step))
    all_steps = np.diff(kept)
    info = {
        "stamps": {
            "median_step_s": float(np.median(all_steps)),
            "p99_step_s": float(np.percentile(all_steps, 99)),
            "max_step_s": float(all_steps.max()),
            "min_step_s": float(all_steps.min()),
            "nominal_rate_hz": 1.0 / dt,
            "max_gap_s": float(max_gap),
            "resampled_segments": sum(row["resampled"] for row in rows),
        },
        "segments": rows,
        "duplicates": int(dup.size),
        "dropped_nonfinite": int(bad.sum()),
        "window_s": list(data.window) if data.window is not None else None,
        "skipped_messages": int(log.skipped_messages),
        "notes": list(log.notes),
        "warnings": list(log.warnings),
    }
    if dup.size:
        info["notes"].append(f"{path.name}: {dup.size} duplicated stamp(s): the first sample of each kept")
    if bad.any():
        info["notes"].append(f"{path.name}: {int(bad.sum())} sample(s) with non-finite values dropped (gaps)")
    return IngestedFile(path, log.sha256, segments, info)


def resample_segment(
    t: np.ndarray, q: np.ndarray, tau: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A segment with jittered stamps on the uniform grid ``t[0] + k·dt`` up to ``t[-1]``.

    Position: interpolating cubic spline (``scipy.interpolate.make_interp_spline``,
    k = 3, not-a-knot ends): twice continuously differentiable, so the
    resampling adds no kinks to the q̇ and q̈ that the zero-phase filter
    differentiates, and its error is O(h⁴) for a smooth motion. Torque:
    piecewise linear (the same function, k = 1): every resampled torque lies
    between two measured ones, so the set never has to contain a torque the
    spline invented by overshooting noise. Called per segment: a gap is
    never interpolated across.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Increasing stamps, s (N ≥ 4).
    q, tau : ndarray, shape (N, n)
        rad, N·m.
    dt : float
        Grid step, s.

    Returns
    -------
    t, q, tau : ndarray
        The grid (s) and the values on it (rad, N·m).
    """
    from scipy.interpolate import make_interp_spline

    count = int(np.floor((t[-1] - t[0]) / dt + 1e-9)) + 1
    grid = t[0] + np.arange(count) * dt
    return grid, make_interp_spline(t, q, k=3, axis=0)(grid), make_interp_spline(t, tau, k=1, axis=0)(grid)
