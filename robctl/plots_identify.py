"""Seed 001 Fig. 6 as a PNG: measured torque inside the identified set's predicted interval.

Source: seeds/001_061f90cfaac33ab3.txt, Fig. 6 ("the identified parameter
sets [Δ], [d] lead to a tight overapproximation [τ*] of the measured motor
torque τ_m"). One panel per joint: the predicted interval [τ̲, τ̄] (N·m)
as a band over time (s), the measured (filtered) torque as a line, and the
samples outside the band (beyond rounding: 1e-9 of the largest torque)
marked. matplotlib is imported inside the function and the figure drawn on
its own Agg canvas (no pyplot state).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .atomic import atomic_save

DPI = 90
MAX_POINTS = 4000
"""Samples drawn per joint; longer records are strided (plot only)."""


def plot_torque_intervals(
    time: np.ndarray,
    tau: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    joint_names: Sequence[str],
    path: Path,
    title: str = "",
) -> Path:
    """Write the Fig. 6 plot of one record to ``path`` (PNG) and return it.

    Parameters
    ----------
    time : ndarray, shape (M,)
        s.
    tau, lower, upper : ndarray, shape (M, n)
        Measured torque and the predicted interval, N·m.
    joint_names : sequence of str, length n
    path : Path
        Output PNG.
    title : str
    """
    fig = torque_interval_figure(time, tau, lower, upper, joint_names, title)
    path.parent.mkdir(parents=True, exist_ok=True)
    return atomic_save(path, lambda tmp: fig.savefig(tmp, format=path.suffix.lstrip(".") or None), "plot")


def torque_interval_figure(
    time: np.ndarray, tau: np.ndarray, lower: np.ndarray, upper: np.ndarray, joint_names: Sequence[str], title: str = ""
) -> Any:
    """The Fig. 6 figure of one record (see `plot_torque_intervals`), not saved.

    Samples outside use `robctl.identification.report.sample_excess`'s rule (beyond
    1e-9 of the largest |τ|; NaN is outside), the rule of the containment figures.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from .plotstyle import PALETTE, fit_ylabel

    n = tau.shape[1]
    step = max(1, time.size // MAX_POINTS)
    t, tm, lo, hi = time[::step], tau[::step], lower[::step], upper[::step]
    tol = 1e-9 * max(1.0, float(np.max(np.abs(tau[np.isfinite(tau)]), initial=0.0)))
    fig = Figure(figsize=(9.0, 0.8 + 1.7 * n), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    for i, ax in enumerate(axes):
        ax.fill_between(t, lo[:, i], hi[:, i], color=PALETTE[0], alpha=0.3, linewidth=0, label="predicted [τ*]")
        ax.plot(t, tm[:, i], color="black", linewidth=0.8, label="measured τ")
        out = ~(np.maximum(lo[:, i] - tm[:, i], tm[:, i] - hi[:, i]) <= tol)  # NaN is outside, as in containment
        if out.any():
            ax.plot(t[out], tm[out, i], "o", color=PALETTE[1], markersize=3, label="outside")
        fit_ylabel(ax, f"τ {joint_names[i]} [N·m]", 8)  # the labels of robctl.plots
        ax.tick_params(labelsize=7)
    axes[0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)  # beside the data
    axes[-1].set_xlabel("time [s]", fontsize=8)
    if title:
        fig.suptitle(title, fontsize=9)
    return fig
