"""Headless PNG plots of runs, comparisons and campaigns (matplotlib, imported lazily, Agg).

Kinds (file names in the output directory):

- ``tracking_error.png``: ‖e‖ (rad) and every joint's error e_i = q_des,i − q_i
  (rad) over time, one line per run;
- ``torques.png``: applied joint torques (N·m) per joint, one line per run;
- ``currents.png`` and ``voltages.png`` (motor-driven robots): armature
  current I (A) per joint with the controller's desired current I* dashed,
  and applied armature voltage v (V) per joint with the commanded voltage
  dotted where the limit clipped it; the drive's current and voltage limits
  (``/plant`` attributes) as grey dashed lines when finite;
- ``bounds-<controller>.png``: for controllers that bound a perturbation,
  the online bound band [/perturbation/lower, /perturbation/upper] (N·m)
  per joint with /perturbation/true drawn inside it, and the samples where
  the true value leaves the band marked;
- ``campaign_errors.png``: distributions over a campaign's plants of the
  tracking-error metrics, one box (with the individual runs) per controller
  and setting (log scale when the values span more than a factor 30).

Existing files are never overwritten: when a name is taken, all the plots of
the call get one suffix, ``-1``, ``-2``… (``tracking_error-1.png``).

A run that did not complete is marked in every legend and title where it
appears: ``pd (interrupted at 0.41 s)``, ``pd (diverged at 0.65 s)``
(`run_label`).

matplotlib is imported inside the functions (robctl's import stays fast)
and figures are drawn on their own Agg canvas, never through pyplot's
global state.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from .compare import PLOT_IDENTITY_ATTRS, IncomparableRunsError, check_comparable, column_names
from .metrics import Campaign, bound_metrics, campaign_metrics
from .paths import safe_filename
from .runlog import RunData, read_run
from .status import RunStatus

DPI = 90
MAX_POINTS = 4000
"""Samples drawn per line; longer series are strided (plots only)."""

RUN_SERIES = ["time", "q", "q_des", "tau", "perturbation/true", "perturbation/lower", "perturbation/upper",
              "current", "voltage", "voltage_command", "controller/current_des"]

CAMPAIGN_METRICS = [(m.key, m.short_label, m.unit) for m in campaign_metrics(Campaign.PLOT)]
"""Panels of the campaign plot, (key, label, unit): the registry's `Campaign.PLOT` metrics."""


def load_for_plot(path: Path) -> RunData:
    """A run file with the series the plots need."""
    return read_run(Path(path), series=RUN_SERIES)


def plot_run(path: Path, out_dir: Path) -> list[Path]:
    """All plots of one run file; returns the PNG paths."""
    return plot_comparison([path], out_dir)


def plot_comparison(paths: Sequence[Path], out_dir: Path, allow_different: bool = False) -> list[Path]:
    """Tracking-error, torque, (motor-driven) current and voltage, and (per bounding run) bound plots.

    Parameters
    ----------
    paths : sequence of Path
        Run files (``.h5``); several runs share the error and torque figures.
    out_dir : Path
        Created if needed. Existing files are kept: if a name is taken,
        the call's plots all get a suffix ``-1``, ``-2``… (`unique_pngs`).
    allow_different : bool
        Overlay runs of different robots or trajectories anyway (the joints
        of the first run's robot are drawn, each run on those it has).

    Returns
    -------
    list of Path
        The PNG files written.

    Raises
    ------
    IncomparableRunsError
        The runs have different robots or trajectories and ``allow_different`` is False.
    """
    runs = [load_for_plot(p) for p in paths]
    problems = check_comparable(runs, PLOT_IDENTITY_ATTRS)
    if problems and not allow_different:
        raise IncomparableRunsError("; ".join(problems) + " — one plot would overlay unrelated joints "
                                    "(pass --allow-different to plot anyway)")
    columns = column_names(runs)
    names = [run_label(run, name) for run, name in zip(runs, columns)]
    figures: list[tuple[str, Callable[[], Any]]] = [
        ("tracking_error", lambda: tracking_error_figure(runs, names)),
        ("torques", lambda: torque_figure(runs, names))]
    motor = [(run, name) for run, name in zip(runs, names) if "current" in run.series]
    if motor:
        motor_runs, motor_names = [r for r, _ in motor], [m for _, m in motor]
        figures += [("currents", lambda: current_figure(motor_runs, motor_names)),
                    ("voltages", lambda: voltage_figure(motor_runs, motor_names))]
    for run, name, column in zip(runs, names, columns):
        if "perturbation/true" in run.series and len(run.series["perturbation/true"]):
            figures.append((f"bounds-{safe_filename(column)}", lambda run=run, name=name: bound_figure(run, name)))
    targets = unique_pngs(Path(out_dir), [stem for stem, _ in figures])
    return [_save(make(), path) for (_, make), path in zip(figures, targets)]


def run_label(run: RunData, name: str) -> str:
    """``name``, marked with the run's status and last time when the run did not complete."""
    status = str(run.attrs.get("status", "?"))
    if status == RunStatus.OK and run.attrs.get("complete") is True:
        return name
    time = run.series.get("time")
    end = run.attrs.get("diverged_at_s", float(time[-1]) if time is not None and len(time) else 0.0)
    return f"{name} ({status} at {float(end):.3g} s)"


def unique_pngs(out_dir: Path, stems: Sequence[str]) -> list[Path]:
    """``out_dir/<stem>.png`` for every stem, or all with one suffix ``-1``, ``-2``… if any is taken.

    Nothing is overwritten (as `robctl.runlog.unique_path` for run files),
    and the plots of one call share their suffix. ``out_dir`` is created.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    i = 0
    while True:
        suffix = f"-{i}" if i else ""
        paths = [out_dir / f"{stem}{suffix}.png" for stem in stems]
        if not any(p.exists() for p in paths):
            return paths
        i += 1


def tracking_error_figure(runs: Sequence[RunData], names: Sequence[str]) -> Any:
    """Figure: ‖e‖ (rad) on top, then e_i (rad) per joint, all runs overlaid."""
    n = _n_joints(runs[0])
    fig, axes = _figure(n + 1, height=1.5)
    for run, name in zip(runs, names):
        t, e = _error(run)
        axes[0].plot(t, np.linalg.norm(e, axis=1), lw=1.0, label=name)
        for j in range(min(n, e.shape[1])):  # another robot's run (--allow-different): shared joints
            axes[j + 1].plot(t, e[:, j], lw=0.9, label=name)
    axes[0].set_ylabel("‖e‖ [rad]", fontsize=8)
    for ax in axes[1:]:
        ax.axhline(0.0, color="0.6", lw=0.5)
    _label_joint_axes(axes, runs[0], n, "e", "rad", "tracking error e = q_des − q")
    return fig


def torque_figure(runs: Sequence[RunData], names: Sequence[str]) -> Any:
    """Figure: applied torque τ_i (N·m) per joint, all runs overlaid."""
    n = _n_joints(runs[0])
    fig, axes = _figure(n, height=1.6)
    for run, name in zip(runs, names):
        t, tau = _thin(run.series["time"], run.series["tau"])
        z = 2.0 - np.tanh(np.abs(np.diff(tau, axis=0)).sum() / max(np.abs(tau).sum(), 1e-12))
        for j in range(min(n, tau.shape[1])):  # chattering commands drawn behind smooth ones (z-order)
            axes[j].plot(t, tau[:, j], lw=0.8, label=name, zorder=z)
    _label_joint_axes(axes, runs[0], n, "τ", "N·m", "applied joint torques", framealpha=0.9)
    return fig


def current_figure(runs: Sequence[RunData], names: Sequence[str]) -> Any:
    """Figure: armature current I_i (A) per joint, desired current I*_i dashed, all runs overlaid.

    I* is the controller's ``current_des`` signal (the current loop's, or the
    RLED controllers' desired current), drawn when logged; the current limit
    ±I_max = ±τ_max / (N K_T) when finite.
    """
    n = _n_joints(runs[0])
    fig, axes = _figure(n, height=1.6)
    for i, (run, name) in enumerate(zip(runs, names)):
        t, current = _thin(run.series["time"], run.series["current"])
        desired = run.series.get("controller/current_des")
        for j in range(min(n, current.shape[1])):
            axes[j].plot(t, current[:, j], lw=0.9, color=f"C{i}", label=f"{name}: I")
        if desired is not None:
            t, desired = _thin(run.series["time"], desired)
            for j in range(min(n, desired.shape[1])):
                axes[j].plot(t, desired[:, j], lw=0.8, ls="--", color=f"C{i}", label=f"{name}: I* (desired)")
    _limit_lines(axes, runs[0], "current_limit", "current limit")
    _label_joint_axes(axes, runs[0], n, "I", "A", "armature currents", framealpha=0.9)
    return fig


def voltage_figure(runs: Sequence[RunData], names: Sequence[str]) -> Any:
    """Figure: applied armature voltage v_i (V) per joint, all runs overlaid.

    The commanded voltage is drawn dotted for a run where the voltage limit
    clipped it; the limit ±v_max as grey dashed lines when finite.
    """
    n = _n_joints(runs[0])
    fig, axes = _figure(n, height=1.6)
    for i, (run, name) in enumerate(zip(runs, names)):
        t, applied, command = _thin(run.series["time"], run.series["voltage"],
                                    run.series.get("voltage_command", run.series["voltage"]))
        clipped = bool(np.any(command != applied))
        for j in range(min(n, applied.shape[1])):
            axes[j].plot(t, applied[:, j], lw=0.9, color=f"C{i}", label=f"{name}: v applied")
            if clipped:
                axes[j].plot(t, command[:, j], lw=0.7, ls=":", color=f"C{i}", label=f"{name}: v commanded")
    _limit_lines(axes, runs[0], "voltage_limit", "voltage limit")
    _label_joint_axes(axes, runs[0], n, "v", "V", "armature voltages", framealpha=0.9)
    return fig


def _limit_lines(axes: Sequence[Any], run: RunData, key: str, label: str) -> None:
    """±limit (``/plant`` attribute ``key``, (n,)) as grey dashed lines on each joint's axis, where finite."""
    limit = run.groups.get("plant", {}).get(key)
    if limit is None:
        return
    limit = np.atleast_1d(np.asarray(limit, dtype=float))
    for j, ax in enumerate(axes[:limit.size]):
        if np.isfinite(limit[j]):
            ax.axhline(limit[j], color="0.5", lw=0.7, ls="--", label=label if j == 0 else None)
            ax.axhline(-limit[j], color="0.5", lw=0.7, ls="--")


def bound_figure(run: RunData, name: str) -> Any:
    """Figure: bound band [lower, upper] (N·m) per joint with the true perturbation inside.

    Samples where the true perturbation leaves the band are marked with red
    crosses; the title gives the fraction of sound samples
    (`robctl.metrics.bound_metrics`, over all samples).
    """
    s = run.series
    n = _n_joints(run)
    t, true, lower, upper = _thin(s["time"], s["perturbation/true"], s["perturbation/lower"],
                                  s["perturbation/upper"])
    outside = np.isfinite(true) & ((true < lower) | (true > upper))
    fig, axes = _figure(n, height=1.6)
    for j, ax in enumerate(axes):
        ax.fill_between(t, lower[:, j], upper[:, j], color="tab:blue", alpha=0.25, lw=0, label="bound [lower, upper]")
        ax.plot(t, true[:, j], color="k", lw=0.8, label="true perturbation")
        if outside[:, j].any():
            ax.plot(t[outside[:, j]], true[outside[:, j], j], "x", color="tab:red", ms=3, label="outside the bound")
    sound = bound_metrics(s["perturbation/true"], s["perturbation/lower"], s["perturbation/upper"]).get(
        "bound_soundness", float("nan"))
    _label_joint_axes(axes, run, n, "w", "N·m", f"{name}: online perturbation bound (sound on {sound:.1%} of samples)")
    return fig


def plot_campaign(rows: Sequence[dict[str, Any]], out_dir: Path,
                  metrics: Sequence[tuple[str, str, str]] = CAMPAIGN_METRICS) -> list[Path]:
    """Error distributions over a campaign's runs (one box per controller and setting).

    Parameters
    ----------
    rows : sequence of dict
        The campaign's per-run table (``campaign.json`` ``runs``): each with
        ``group`` (controller and setting label), ``status`` and the metrics.
    out_dir : Path
        Created if needed.
    metrics : sequence of (key, label, unit)
        Panels, left to right.

    Returns
    -------
    list of Path
        ``[out_dir / "campaign_errors.png"]`` (``campaign_errors-1.png``… if taken).
    """
    (path,) = unique_pngs(Path(out_dir), ["campaign_errors"])
    return [_save(campaign_figure(rows, metrics), path)]


def campaign_figure(rows: Sequence[dict[str, Any]], metrics: Sequence[tuple[str, str, str]]) -> Any:
    """Figure: per metric, a horizontal box plot over the completed runs of each group, runs as dots."""
    groups = list(dict.fromkeys(str(r["group"]) for r in rows))
    fig, axes = _figure(1, height=0.9 + 0.45 * len(groups), ncols=len(metrics), width=2.9 * len(metrics) + 2.2,
                        sharey=True)
    rng = np.random.default_rng(0)  # jitter of the dots only
    positions = np.arange(len(groups), 0, -1)  # first group on top
    for ax, (key, label, unit) in zip(axes, metrics):
        data = [np.array([r[key] for r in rows if str(r["group"]) == g and r.get("status") == RunStatus.OK
                          and r.get(key) is not None], dtype=float) for g in groups]
        ax.boxplot([d if d.size else [np.nan] for d in data], positions=positions, orientation="horizontal",
                   showfliers=False, widths=0.5)
        for y, d in zip(positions, data):
            ax.plot(d, y + rng.uniform(-0.15, 0.15, d.size), ".", ms=4, alpha=0.7)
        if _spans_decades(data):
            from matplotlib.ticker import NullFormatter

            ax.set_xscale("log")
            ax.xaxis.set_minor_formatter(NullFormatter())  # labelled minor ticks overlap on a short span
        ax.set_xlabel(f"{label} [{unit}]", fontsize=8)
        ax.set_title(f"{label} over plants", fontsize=9)
        ax.grid(axis="x", alpha=0.3)
    axes[0].set_yticks(positions, [_group_tick(rows, g) for g in groups], fontsize=7)
    diverged = sum(r.get("status") == RunStatus.DIVERGED for r in rows)
    failed = sum(r.get("status") not in (RunStatus.OK, RunStatus.DIVERGED) for r in rows)
    fig.suptitle(f"campaign: {len(rows)} runs, {diverged} diverged, {failed} failed "
                 "(boxes and dots: completed runs)", fontsize=9)
    return fig


# -- helpers --------------------------------------------------------------------

def _figure(nrows: int, height: float, ncols: int = 1, width: float = 9.0,
            sharey: bool = False) -> tuple[Any, list[Any]]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, 0.8 + height * nrows), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, sharex=ncols == 1, sharey=sharey, squeeze=False).ravel().tolist()
    for ax in axes:
        ax.tick_params(labelsize=7)
    return fig, axes


def _label_joint_axes(axes: Sequence[Any], run: RunData, n: int, symbol: str, unit: str, title: str,
                      framealpha: float | None = None) -> None:
    """Y labels "<symbol> <joint> [<unit>]" on the last n axes; title and legend on the first; time below.

    The legend sits beside the first axes (outside them), so it never covers data.

    ``framealpha`` is the legend's (None: matplotlib's default).
    """
    for ax, joint in zip(axes[-n:], _joint_names(run, n)):
        ax.set_ylabel(f"{symbol} {joint} [{unit}]", fontsize=8)
    axes[0].set_title(_title(run, title), fontsize=9)
    axes[0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                   framealpha=framealpha)  # beside the axes, never over the data
    axes[-1].set_xlabel("time [s]", fontsize=8)


def _save(fig: Any, path: Path) -> Path:
    fig.savefig(path, format="png", dpi=DPI)
    return path


def _thin(time: np.ndarray, *series: np.ndarray) -> tuple[np.ndarray, ...]:
    """Series strided to at most `MAX_POINTS` samples (all cut to the shortest length)."""
    rows = min(len(time), *(len(s) for s in series))
    step = max(1, int(np.ceil(rows / MAX_POINTS)))
    return tuple(np.asarray(a[:rows:step]) for a in (time, *series))


def _error(run: RunData) -> tuple[np.ndarray, np.ndarray]:
    t, q_des, q = _thin(run.series["time"], run.series["q_des"], run.series["q"])
    return t, q_des - q


def _n_joints(run: RunData) -> int:
    return int(run.attrs.get("n_joints", run.series["q"].shape[1]))


def _joint_names(run: RunData, n: int) -> list[str]:
    names = run.attrs.get("joint_names")
    return list(names) if isinstance(names, list) and len(names) == n else [f"q{j + 1}" for j in range(n)]


def _title(run: RunData, what: str) -> str:
    return f"{run.attrs.get('spec_name', '')} on {run.attrs.get('robot', '?')}: {what}"


def _spans_decades(data: Sequence[np.ndarray], ratio: float = 30.0) -> bool:
    """Whether positive values span more than ``ratio`` (then a log axis reads better)."""
    values = np.concatenate([d for d in data if d.size] or [np.zeros(0)])
    values = values[values > 0]
    return values.size > 1 and values.max() / values.min() > ratio and values.size == sum(d.size for d in data)


def _group_tick(rows: Sequence[dict[str, Any]], group: str) -> str:
    """Tick label of a group: its name, plus how many runs completed when not all did."""
    members = [r for r in rows if str(r["group"]) == group]
    ok = sum(r.get("status") == RunStatus.OK for r in members)
    return group if ok == len(members) else f"{group} — {ok}/{len(members)} completed"

