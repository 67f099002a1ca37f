"""How a run's time series is drawn on a panel: lines, envelopes of chattering traces, clipped diverged runs.

`draw_traces` draws a panel's `Trace` objects (time in s, values in the
panel's unit, one per run), the figures of `robctl.plots` share it:

- a trace with more samples than pixel columns that reverses direction
  within most columns (a chattering command, `chatters`) is drawn as its
  min/max band per pixel column (`pixel_columns`) with a line of its mean
  (`envelope`), never as a solid band of overdrawn line;
- any other trace is a line strided to at most `MAX_POINTS` samples (`thin`);
- the y range is set by the runs that did not diverge; a diverged run's
  trace is clipped at the axis, with a triangle where it leaves the range
  (`clip_diverged`).

Dense lines and bands are rasterised inside vector files
(`robctl.plotstyle.dense`). matplotlib is never imported here: the
functions draw on the axes they are given.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .plotstyle import LineStyle, dense

MAX_POINTS = 4000
"""Samples drawn per line; longer series are strided (plots only)."""


@dataclass
class Trace:
    """One line to draw on a panel (`draw_traces`).

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times, s.
    y : ndarray, shape (N,)
        Values, in the panel's unit (rad, N·m…); NaN or inf where a
        diverged run blew up.
    label : str
        Legend label (the run's name, `robctl.plots.run_label`).
    style : LineStyle
        Colour and line style of the run's label (`robctl.plotstyle.label_styles`).
    diverged : bool
        Whether the run diverged: its trace does not set the y range (`clip_diverged`).
    """

    t: np.ndarray
    y: np.ndarray
    label: str
    style: LineStyle
    diverged: bool = False


def pixel_columns(ax: Any) -> int:
    """About how many pixel columns the axes span (its width at the figure's dpi).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        A panel of a figure (its position is in figure fractions, the
        figure's width in inches, its dpi in pixels per inch).

    Returns
    -------
    int
        Width in pixels, at least 50.
    """
    fig = ax.figure
    return max(50, int(ax.get_position().width * fig.get_figwidth() * fig.dpi))


def chatters(y: np.ndarray, columns: int) -> bool:
    """Whether a trace would overdraw when drawn as a line: a chattering signal.

    True when there are at least 4 samples per pixel column and, in most
    columns, the trace travels at least 4 times its own range there (it
    goes back and forth: a smooth or single-hump stretch travels at most
    twice its range) over more than 1 % of the whole range (noise a pixel
    wide is not overdraw). Also true when it turns back more often than
    there are pixel columns while most columns span more than 10 % of the
    range (a noisy but smooth torque, a 2 % fuzz, stays a line): a
    chattering command with a period of a few samples (r-α's wrist torques
    at 4 ms, ~10 samples a period) travels under 4 ranges per column, yet
    as a line it is a solid band over the other runs.

    Parameters
    ----------
    y : ndarray, shape (N,)
        The trace's values (any unit; only ratios of ranges matter).
    columns : int
        Pixel columns of the panel (`pixel_columns`); the samples are split
        in that many equal runs.

    Returns
    -------
    bool
        True when the trace is to be drawn as its `envelope`; False for a
        short trace (under 4 samples a column) or one with NaN or inf.
    """
    y = np.asarray(y, dtype=float)
    if len(y) < 4 * columns or not np.isfinite(y).all():
        return False
    span = float(y.max() - y.min())
    if span == 0:
        return False
    edges = np.linspace(0, len(y), columns + 1).astype(int)[:-1]
    travel = np.add.reduceat(np.append(np.abs(np.diff(y)), 0.0), edges)
    spread = np.maximum.reduceat(y, edges) - np.minimum.reduceat(y, edges)
    wide = spread > 0.01 * span
    back_and_forth = wide & (travel >= 4 * spread)
    if back_and_forth.mean() > 0.5:
        return True
    steps = np.diff(y)
    steps = steps[steps != 0]
    reversals = int(np.count_nonzero(np.sign(steps[1:]) != np.sign(steps[:-1])))
    return bool(reversals > columns and (spread > 0.1 * span).mean() > 0.5)


def envelope(t: np.ndarray, y: np.ndarray, columns: int) -> tuple[np.ndarray, ...]:
    """Per pixel column (``columns`` equal runs of samples): mean time, min, max and mean of ``y``.

    The mean is over the column and its two neighbours: a command chattering
    with a period of a few samples aliases in a one-column mean (a column
    holds an odd count of ±A half-periods), which drew the "mean" as a
    chattering line of its own.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Sample times, s.
    y : ndarray, shape (N,)
        Values (the panel's unit), finite.
    columns : int
        Number of pixel columns (`pixel_columns`), at most N.

    Returns
    -------
    tuple of ndarray, each shape (columns,)
        Mean time (s), minimum, maximum and the three-column mean of ``y``
        (``y``'s unit) per column.
    """
    edges = np.linspace(0, len(y), columns + 1).astype(int)[:-1]
    counts = np.diff(np.append(edges, len(y)))
    window = np.ones(3)
    mean = np.convolve(np.add.reduceat(y, edges), window, mode="same") / np.convolve(
        counts.astype(float), window, mode="same"
    )
    return (np.add.reduceat(t, edges) / counts, np.minimum.reduceat(y, edges), np.maximum.reduceat(y, edges), mean)


def draw_traces(ax: Any, traces: Sequence[Trace], lw: float = 0.9) -> None:
    """Draw traces on ``ax``: lines, or envelope and mean line where a trace `chatters`; then `clip_diverged`.

    Chattering traces go behind smooth ones (z-order), so a band never hides a line.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The panel.
    traces : sequence of Trace
        The runs' traces on this panel, in legend order.
    lw : float
        Line width, points.

    Notes
    -----
    A smooth trace is strided to at most `MAX_POINTS` samples (`thin`); an
    envelope is a band (``gid="envelope"``, no legend entry) and its mean
    line (``gid="envelope-mean"``, the trace's legend entry).
    """
    columns = pixel_columns(ax)
    for trace in traces:
        style = trace.style
        if chatters(trace.y, columns):
            tb, lo, hi, mean = envelope(np.asarray(trace.t, dtype=float), np.asarray(trace.y, dtype=float), columns)
            ax.fill_between(
                tb,
                lo,
                hi,
                color=style.color,
                alpha=0.3,
                lw=0,
                zorder=1.5,
                rasterized=dense(tb),
                gid="envelope",
                label="_envelope",
            )
            ax.plot(
                tb,
                mean,
                color=style.color,
                ls=style.linestyle,
                lw=lw,
                zorder=1.6,
                label=trace.label,
                rasterized=dense(tb),
                gid="envelope-mean",
            )
        else:
            t, y = thin(trace.t, trace.y)
            ax.plot(
                t, y, color=style.color, ls=style.linestyle, lw=lw, zorder=2.0, label=trace.label, rasterized=dense(t)
            )
    clip_diverged(ax, traces)


def clip_diverged(ax: Any, traces: Sequence[Trace], margin: float = 0.08) -> None:
    """Y limits from the runs that did not diverge; a diverged trace leaving them is marked where it does.

    The mark is a triangle at the axis edge (``gid="diverged-clip"``, up or
    down) at the first sample outside the range. Nothing changes when every
    run (or none) diverged, and on a log y axis.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The panel, its traces already drawn.
    traces : sequence of Trace
        The traces drawn on ``ax``.
    margin : float
        Padding of the range on each side, as a fraction of the kept
        traces' range (of their largest magnitude, at least 1, when the
        range is empty).
    """
    kept = [tr.y[np.isfinite(tr.y)] for tr in traces if not tr.diverged]
    kept = [k for k in kept if k.size]
    if not kept or all(not tr.diverged for tr in traces):
        return
    lo = min(float(k.min()) for k in kept)
    hi = max(float(k.max()) for k in kept)
    pad = margin * (hi - lo) if hi > lo else max(abs(hi), 1.0) * margin
    lo, hi = lo - pad, hi + pad
    if ax.get_yscale() == "log":
        return
    clipped = False
    for tr in traces:
        if not tr.diverged:
            continue
        y = np.asarray(tr.y, dtype=float)
        out = np.flatnonzero(~np.isfinite(y) | (y > hi) | (y < lo))
        if out.size:
            k = out[0]
            up = not (np.isfinite(y[k]) and y[k] < lo)
            ax.plot(
                [tr.t[k]],
                [hi if up else lo],
                marker="^" if up else "v",
                ms=6,
                color=tr.style.color,
                clip_on=False,
                ls="none",
                zorder=4,
                gid="diverged-clip",
                label="_diverged",
            )
            clipped = True
    if clipped:
        ax.set_ylim(lo, hi)


def thin(time: np.ndarray, *series: np.ndarray) -> tuple[np.ndarray, ...]:
    """Series strided to at most `MAX_POINTS` samples (all cut to the shortest length).

    Parameters
    ----------
    time : ndarray, shape (N,)
        Sample times, s.
    *series : ndarray, shape (M, ...)
        Series sampled at ``time`` (their first axis is time).

    Returns
    -------
    tuple of ndarray
        ``time`` and every series, cut to ``min(N, M…)`` rows and taking
        every k-th row, k the smallest stride that leaves at most
        `MAX_POINTS` rows.
    """
    rows = min(len(time), *(len(s) for s in series))
    step = max(1, int(np.ceil(rows / MAX_POINTS)))
    return tuple(np.asarray(a[:rows:step]) for a in (time, *series))
