"""Headless plots of runs, comparisons and campaigns (matplotlib, imported lazily, Agg).

Kinds (file names in the output directory; ``.png``, ``.pdf`` or ``.svg``
by `FigureOptions.format`):

- ``tracking_error``: ‖e‖ (rad) with the ε band and the settle time, and
  every joint's error e_i = q_des,i − q_i (rad) over time, one line per run;
- ``joints``: q_i (rad) per joint against the reference q_des,i (dashed);
- ``torques``: applied joint torques (N·m) per joint, one line per run, the
  torque limits ±τ_max as grey dashed lines and the stretches where a run's
  command was saturated as a strip in its colour along the panel's bottom;
- ``currents`` and ``voltages`` (motor-driven robots): armature
  current I (A) per joint with the controller's desired current I* dashed,
  and applied armature voltage v (V) per joint with the commanded voltage
  dotted where the limit clipped it; the drive's current and voltage limits
  (``/plant`` attributes) as grey dashed lines when finite;
- ``ultimate`` (controllers that declare an ultimate bound): the bounded
  signal (‖r‖ of IA-PB) against its theoretical ultimate bound;
- ``bounds-<controller>``: for controllers that bound a perturbation,
  the online bound band [/perturbation/lower, /perturbation/upper] (N·m)
  per joint with /perturbation/true drawn inside it, and the samples where
  the true value leaves the band marked — with exactly the tolerance of the
  ``bound_soundness`` metric (`robctl.metrics.inside_bound`);
- ``campaign_errors``: distributions over a campaign's plants of the
  tracking-error metrics, one box (with the individual runs) per controller
  and setting (log scale when the values span more than a factor 30).

Drawing rules, shared by every figure of a call (and of a report):

- each label (controller, setting) has one colour and line style
  (`label_styles`, the Okabe–Ito colour-blind-safe palette), in the order
  the labels are given (the spec's controller order); box-plot medians are
  neutral dark grey;
- a trace with more samples than pixel columns that reverses direction
  within most columns (a chattering command) is drawn as its min/max
  envelope per pixel column with a line of its mean
  (`robctl.plots_traces.envelope`), never as a solid band of overdrawn line;
- the y range of a panel is set by the runs that did not diverge; a
  diverged run's trace is clipped at the axis, with a triangle where it
  leaves the range (`robctl.plots_traces.clip_diverged`);
- the layout is constrained, and a y label longer than its panel is tall is
  broken in two lines and shrunk until it fits (`fit_ylabel`): long joint
  names (UR5's ``shoulder_pan_joint``) are never clipped;
- dense traces are rasterised inside vector files (PDF, SVG), whose text
  stays text (TrueType fonts, fonttype 42).

`FigureOptions` gives the format, dpi, size and style: ``paper`` is serif
(STIX, Times-like), 3.5 in wide (one column of a two-column paper), small
fonts, legends above the panels and no titles (a paper's caption is the
title).

Existing files are never overwritten silently: ``exist="refuse"`` raises
`robctl.errors.SpecError` naming the file (``robctl plot`` without
``--force``), ``"overwrite"`` replaces it (``--force``), ``"suffix"`` gives
all the plots of the call one suffix ``-1``, ``-2``… (``robctl compare --plot``).

A run that did not complete is marked in every legend and title where it
appears: ``pd (interrupted at 0.41 s)``, ``pd (diverged at 0.65 s)``
(`run_label`).

matplotlib is imported inside the functions (robctl's import stays fast)
and figures are drawn on their own Agg canvas, never through pyplot's
global state (styles apply through ``matplotlib.rc_context`` while a figure
is built and saved).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .comparison import PLOT_IDENTITY_ATTRS, IncomparableRunsError, check_comparable, column_names
from .metrics import bound_metrics, format_fraction, format_value, inside_bound
from .paths import safe_filename
from .plots_campaign import CAMPAIGN_METRICS, ECDF_BELOW, campaign_figure, parameter_scatter_figure, plot_campaign  # noqa: F401
from .plots_traces import Trace, draw_traces, thin
from .plotstyle import (  # noqa: F401
    DEFAULT_OPTIONS,
    DPI,
    ENVELOPE_NOTE,
    FORMATS,
    LINESTYLES,
    MEDIAN_COLOR,
    PALETTE,
    PAPER_WIDTH_IN,
    RASTER_POINTS,
    FigureOptions,
    LineStyle,
    dense,
    figure_title,
    fit_ylabel,
    joint_names,
    label_joint_axes,
    label_styles,
    new_figure,
    output_paths,
    parse_size,
    save_figure,
    styled,
    unique_pngs,
)
from .runlog import RunData, read_run
from .status import RunStatus
from .units import joint_units_text

RUN_SERIES = [
    "time",
    "q",
    "q_des",
    "tau",
    "saturated",
    "perturbation/true",
    "perturbation/lower",
    "perturbation/upper",
    "current",
    "voltage",
    "voltage_command",
    "controller/current_des",
]


def load_for_plot(path: Path) -> RunData:
    """A run file with the series the plots need (and the signal of a declared ultimate bound)."""
    path = Path(path)
    head = read_run(path)
    extra = head.summary.get("ultimate_signal")
    wanted = [name for name in RUN_SERIES if name != "saturated" or name in head.units]  # synthetic files lack it
    return read_run(path, series=wanted + ([f"controller/{extra}"] if isinstance(extra, str) and extra else []))


def plot_run(path: Path, out_dir: Path, options: FigureOptions = DEFAULT_OPTIONS, exist: str = "suffix") -> list[Path]:
    """All plots of one run file; returns the paths written (see `plot_comparison`)."""
    return plot_comparison([path], out_dir, options=options, exist=exist)


def plot_comparison(
    paths: Sequence[Path],
    out_dir: Path,
    allow_different: bool = False,
    options: FigureOptions = DEFAULT_OPTIONS,
    exist: str = "suffix",
) -> list[Path]:
    """Tracking-error, joint, torque, (motor-driven) current and voltage, ultimate-bound and bound plots.

    Parameters
    ----------
    paths : sequence of Path
        Run files (``.h5``); several runs share the error, joint and torque figures.
    out_dir : Path
        Created if needed.
    allow_different : bool
        Overlay runs of different robots or trajectories anyway (the joints
        of the first run's robot are drawn, each run on those it has).
    options : FigureOptions
        Format, dpi, size, style.
    exist : {"suffix", "refuse", "overwrite"}
        When a file name is taken: all the call's plots get one suffix
        ``-1``, ``-2``…; or `SpecError` naming it; or it is replaced.

    Returns
    -------
    list of Path
        The files written.

    Raises
    ------
    IncomparableRunsError
        The runs have different robots or trajectories and ``allow_different`` is False.
    SpecError
        ``exist="refuse"`` and a file is there.
    """
    runs = [load_for_plot(p) for p in paths]
    problems = check_comparable(runs, PLOT_IDENTITY_ATTRS)
    if problems and not allow_different:
        raise IncomparableRunsError(
            "; ".join(problems) + " — one plot would overlay unrelated joints (pass --allow-different to plot anyway)"
        )
    figures = run_figures(runs, column_names(runs), options)
    targets = output_paths(Path(out_dir), [stem for stem, _, _ in figures], options.format, exist)
    with styled(options):
        return [save_figure(make(), path, options) for (_, _, make), path in zip(figures, targets)]


def run_figures(
    runs: Sequence[RunData], columns: Sequence[str], options: FigureOptions = DEFAULT_OPTIONS
) -> list[tuple[str, str, Callable[[], Any]]]:
    """The figures of runs as (file stem, caption, maker), one `label_styles` shared by all.

    ``columns`` are the runs' names (`robctl.comparison.column_names`); the
    legends mark incomplete runs (`run_label`). The report draws the same list.
    """
    names = [run_label(run, name) for run, name in zip(runs, columns)]
    styles = label_styles(names)
    kw = {"styles": styles, "options": options}
    figures: list[tuple[str, str, Callable[[], Any]]] = [
        (
            "tracking_error",
            "Tracking error: ‖e‖ (ε band shaded, settle time dotted) and e_i = q_des,i − q_i per joint",
            lambda: tracking_error_figure(runs, names, **kw),
        ),
        (
            "joints",
            "Joint positions q_i against the reference q_des,i (dashed)",
            lambda: joint_figure(runs, names, **kw),
        ),
        (
            "torques",
            "Applied joint torques (limits dashed; saturated stretches as strips along the bottom)",
            lambda: torque_figure(runs, names, **kw),
        ),
    ]
    motor = [(run, name) for run, name in zip(runs, names) if "current" in run.series]
    if motor:
        motor_runs, motor_names = [r for r, _ in motor], [m for _, m in motor]
        figures += [
            ("currents", "Armature currents (desired dashed)", lambda: current_figure(motor_runs, motor_names, **kw)),
            ("voltages", "Armature voltages", lambda: voltage_figure(motor_runs, motor_names, **kw)),
        ]
    if any(_ultimate(run) is not None for run in runs):
        figures.append(
            (
                "ultimate",
                "Signals with a theoretical ultimate bound against that bound (dashed)",
                lambda: ultimate_figure(runs, names, **kw),
            )
        )
    for run, name, column in zip(runs, names, columns):
        if "perturbation/true" in run.series and len(run.series["perturbation/true"]):
            figures.append(
                (
                    f"bounds-{safe_filename(column)}",
                    f"{name}: online perturbation bound band",
                    lambda run=run, name=name: bound_figure(run, name, options=options),
                )
            )
    return figures


def run_label(run: RunData, name: str) -> str:
    """``name``, marked with the run's status and last time when the run did not complete."""
    status = str(run.attrs.get("status", "?"))
    if status == RunStatus.OK and run.attrs.get("complete") is True:
        return name
    time = run.series.get("time")
    end = run.attrs.get("diverged_at_s", float(time[-1]) if time is not None and len(time) else 0.0)
    return f"{name} ({status} at {float(end):.3g} s)"


def tracking_error_figure(
    runs: Sequence[RunData],
    names: Sequence[str],
    styles: Mapping[str, LineStyle] | None = None,
    options: FigureOptions = DEFAULT_OPTIONS,
) -> Any:
    """Figure: ‖e‖ (rad) on top with the ε band and settle time, then e_i (rad) per joint, all runs overlaid.

    ε (``epsilon_rad``) and the settle time (``settle_time_s``) are the first
    run's summary settings; ``options.log_y`` draws ‖e‖ on a log axis.
    """
    styles = styles or label_styles(names)
    n = _n_joints(runs[0])
    with styled(options):
        fig, axes = new_figure(n + 1, height=1.5, options=options)
        panels: list[list[Trace]] = [[] for _ in range(n + 1)]
        for run, name in zip(runs, names):
            t, e = _error(run)
            panels[0].append(Trace(t, np.linalg.norm(e, axis=1), name, styles[name], _diverged(run)))
            for j in range(min(n, e.shape[1])):  # another robot's run (--allow-different): shared joints
                panels[j + 1].append(Trace(t, e[:, j], name, styles[name], _diverged(run)))
        for ax, traces in zip(axes, panels):
            draw_traces(ax, traces, lw=1.0 if ax is axes[0] else 0.9)
        _epsilon_and_settle(axes, runs[0], options)
        if options.log_y:
            axes[0].set_yscale("log")
        axes[0].set_ylabel(f"‖e‖ [{joint_units_text('rad', runs[0].joint_types)}]", fontsize=options.fonts["label"])
        for ax in axes[1:]:
            ax.axhline(0.0, color="0.6", lw=0.5)
        label_joint_axes(axes, runs[0], n, "e", "rad", "tracking error e = q_des − q", options=options)
    return fig


def joint_figure(
    runs: Sequence[RunData],
    names: Sequence[str],
    styles: Mapping[str, LineStyle] | None = None,
    options: FigureOptions = DEFAULT_OPTIONS,
) -> Any:
    """Figure: q_i (rad) per joint of every run, with the first run's reference q_des,i dashed black."""
    styles = styles or label_styles(names)
    n = _n_joints(runs[0])
    with styled(options):
        fig, axes = new_figure(n, height=1.5, options=options)
        t, q_des = thin(runs[0].series["time"], runs[0].series["q_des"])
        for j, ax in enumerate(axes):
            ax.plot(t, q_des[:, j], color="k", lw=0.8, ls=(0, (4, 2)), label="q_des (reference)", zorder=3)
        panels: list[list[Trace]] = [[] for _ in range(n)]
        for run, name in zip(runs, names):
            for j in range(min(n, run.series["q"].shape[1])):
                panels[j].append(Trace(run.series["time"], run.series["q"][:, j], name, styles[name], _diverged(run)))
        for ax, traces in zip(axes, panels):
            draw_traces(ax, traces, lw=0.9)
        label_joint_axes(axes, runs[0], n, "q", "rad", "joint positions q against q_des", options=options)
    return fig


def torque_figure(
    runs: Sequence[RunData],
    names: Sequence[str],
    styles: Mapping[str, LineStyle] | None = None,
    options: FigureOptions = DEFAULT_OPTIONS,
) -> Any:
    """Figure: applied torque τ_i (N·m) per joint, all runs overlaid, limits and saturated stretches.

    The limit ±τ_max (grey dashed) is the spec's ``actuators.torque_limit``
    when given, else the torque of the saturated samples (where the
    command was clipped, |τ| = τ_max); a run's saturated stretches
    (``/saturated``, torque-driven robots) are a strip in its colour along
    the bottom of the panel (`_shade_saturation`).
    """
    styles = styles or label_styles(names)
    n = _n_joints(runs[0])
    with styled(options):
        fig, axes = new_figure(n, height=1.6, options=options)
        panels: list[list[Trace]] = [[] for _ in range(n)]
        for run, name in zip(runs, names):
            tau = run.series["tau"]
            for j in range(min(n, tau.shape[1])):
                panels[j].append(Trace(run.series["time"], tau[:, j], name, styles[name], _diverged(run)))
        for ax, traces in zip(axes, panels):
            draw_traces(ax, traces, lw=0.8)
        for k, (run, name) in enumerate(zip(runs, names)):
            _shade_saturation(axes, run, f"{name}: saturated (strip)", styles[name], k)
        _torque_limit_lines(axes, runs)
        label_joint_axes(axes, runs[0], n, "τ", "N·m", "applied joint torques", framealpha=0.9, options=options)
    return fig


def current_figure(
    runs: Sequence[RunData],
    names: Sequence[str],
    styles: Mapping[str, LineStyle] | None = None,
    options: FigureOptions = DEFAULT_OPTIONS,
) -> Any:
    """Figure: armature current I_i (A) per joint, desired current I*_i dashed, all runs overlaid.

    I* is the controller's ``current_des`` signal (the current loop's, or the
    RLED controllers' desired current), drawn when logged; the current limit
    ±I_max = ±τ_max / (N K_T) when finite.
    """
    styles = styles or label_styles(names)
    n = _n_joints(runs[0])
    with styled(options):
        fig, axes = new_figure(n, height=1.6, options=options)
        for run, name in zip(runs, names):
            color = styles[name].color
            t, current = thin(run.series["time"], run.series["current"])
            desired = run.series.get("controller/current_des")
            for j in range(min(n, current.shape[1])):
                axes[j].plot(t, current[:, j], lw=0.9, color=color, label=f"{name}: I", rasterized=dense(t))
            if desired is not None:
                t, desired = thin(run.series["time"], desired)
                for j in range(min(n, desired.shape[1])):
                    axes[j].plot(
                        t,
                        desired[:, j],
                        lw=0.8,
                        ls="--",
                        color=color,
                        label=f"{name}: I* (desired)",
                        rasterized=dense(t),
                    )
        _limit_lines(axes, runs[0], "current_limit", "current limit")
        label_joint_axes(axes, runs[0], n, "I", "A", "armature currents", framealpha=0.9, options=options)
    return fig


def voltage_figure(
    runs: Sequence[RunData],
    names: Sequence[str],
    styles: Mapping[str, LineStyle] | None = None,
    options: FigureOptions = DEFAULT_OPTIONS,
) -> Any:
    """Figure: applied armature voltage v_i (V) per joint, all runs overlaid.

    The commanded voltage is drawn dotted for a run where the voltage limit
    clipped it; the limit ±v_max as grey dashed lines when finite.
    """
    styles = styles or label_styles(names)
    n = _n_joints(runs[0])
    with styled(options):
        fig, axes = new_figure(n, height=1.6, options=options)
        for run, name in zip(runs, names):
            color = styles[name].color
            t, applied, command = thin(
                run.series["time"], run.series["voltage"], run.series.get("voltage_command", run.series["voltage"])
            )
            clipped = bool(np.any(command != applied))
            for j in range(min(n, applied.shape[1])):
                axes[j].plot(t, applied[:, j], lw=0.9, color=color, label=f"{name}: v applied", rasterized=dense(t))
                if clipped:
                    axes[j].plot(
                        t, command[:, j], lw=0.7, ls=":", color=color, label=f"{name}: v commanded", rasterized=dense(t)
                    )
        _limit_lines(axes, runs[0], "voltage_limit", "voltage limit")
        label_joint_axes(axes, runs[0], n, "v", "V", "armature voltages", framealpha=0.9, options=options)
    return fig


def ultimate_figure(
    runs: Sequence[RunData],
    names: Sequence[str],
    styles: Mapping[str, LineStyle] | None = None,
    options: FigureOptions = DEFAULT_OPTIONS,
) -> Any:
    """Figure: each run's ultimately bounded signal (``ultimate_signal``, e.g. ‖r‖) against its bound.

    The theoretical bound (``ultimate_bound``) is a dashed line in the run's
    colour from the settle time on, where the theory says the signal stays
    below it (seed 001 §III-B, GUUB); runs without a declared bound are left out.
    """
    styles = styles or label_styles(names)
    with styled(options):
        fig, axes = new_figure(1, height=2.2, options=options)
        ax = axes[0]
        traces = []
        units = []
        for run, name in zip(runs, names):
            found = _ultimate(run)
            if found is None:
                continue
            signal, values, bound, unit = found
            units.append(unit)
            traces.append(
                Trace(run.series["time"][: len(values)], values, f"{name}: {signal}", styles[name], _diverged(run))
            )
        draw_traces(ax, traces, lw=0.9)
        settle = float(runs[0].summary.get("settle_time_s", 0.0) or 0.0)
        last = 0.0
        for run, name in zip(runs, names):
            found = _ultimate(run)
            t_end = float(run.series["time"][-1])
            last = max(last, t_end)
            if found is not None and math.isfinite(found[2]) and settle < t_end:  # none after the run's end
                ax.plot(
                    [settle, t_end],
                    [found[2], found[2]],
                    color=styles[name].color,
                    ls="--",
                    lw=1.0,
                    label=f"{name}: ultimate bound {format_value(found[2])}",
                )
        if 0 < settle < last:
            ax.axvline(settle, color="0.4", ls=":", lw=0.8)
        elif settle >= last > 0:
            ax.plot(
                [],
                [],
                ls="none",
                gid="settle-after-end",  # a legend entry: over the traces it overdrew
                label=f"settle time {format_value(settle)} s is after\nthe run's end: no bound to check",
            )
        unit = " / ".join(dict.fromkeys(u for u in units if u)) or "—"
        ax.set_ylabel(f"bounded signal [{unit}]", fontsize=options.fonts["label"])
        label_joint_axes(
            axes, runs[0], 0, "", "", "ultimately bounded signal against its theoretical bound", options=options
        )
    return fig


def _limit_lines(axes: Sequence[Any], run: RunData, key: str, label: str) -> None:
    """±limit (``/plant`` attribute ``key``, (n,)) as grey dashed lines on each joint's axis, where finite."""
    limit = run.groups.get("plant", {}).get(key)
    if limit is None:
        return
    _hlines(axes, np.atleast_1d(np.asarray(limit, dtype=float)), label)


def _hlines(axes: Sequence[Any], limit: np.ndarray, label: str) -> None:
    labelled = False
    for j, ax in enumerate(axes[: limit.size]):
        if np.isfinite(limit[j]):
            ax.axhline(limit[j], color="0.5", lw=0.7, ls="--", label=None if labelled else label)
            ax.axhline(-limit[j], color="0.5", lw=0.7, ls="--")
            labelled = True


def torque_limits(runs: Sequence[RunData]) -> np.ndarray | None:
    """The torque limits τ_max (n,) N·m of the runs' robot, NaN where unknown; None when none is known.

    The spec's ``actuators.torque_limit`` (scalar or per joint) when the
    spec gives one, else the largest |τ| at samples flagged ``/saturated``
    of a torque-driven run (there the command was clipped to ±τ_max).
    """
    import yaml

    n = _n_joints(runs[0])
    limit = np.full(n, np.nan)
    try:
        spec = yaml.safe_load(str(runs[0].attrs.get("spec_yaml", ""))) or {}
    except yaml.YAMLError:
        spec = {}
    actuators = spec.get("actuators") if isinstance(spec, dict) else None
    if isinstance(actuators, dict) and actuators.get("torque_limit") is not None and actuators.get("saturate", True):
        given = np.broadcast_to(np.asarray(actuators["torque_limit"], dtype=float), (n,))
        limit[:] = given
    for run in runs:
        sat, tau = run.series.get("saturated"), run.series.get("tau")
        if sat is None or tau is None or "current" in run.series or sat.shape != tau.shape:
            continue
        sat = sat.astype(bool)
        for j in range(min(n, tau.shape[1])):
            if np.isnan(limit[j]) and sat[:, j].any():
                limit[j] = float(np.max(np.abs(tau[sat[:, j], j])))
    return limit if np.isfinite(limit).any() else None


def _torque_limit_lines(axes: Sequence[Any], runs: Sequence[RunData]) -> None:
    limit = torque_limits(runs)
    if limit is not None:
        _hlines(axes, limit, "torque limit ±τ_max")


def _shade_saturation(axes: Sequence[Any], run: RunData, label: str, style: LineStyle, k: int = 0) -> None:
    """The stretches where ``/saturated`` flags joint j, as a strip in the run's colour along the bottom of axis j.

    Run ``k`` (from 0) has the ``k``-th strip (5 % of the axes high each), so
    the runs' strips never overlap; torque-driven runs only.
    """
    sat = run.series.get("saturated")
    if sat is None or "current" in run.series or not len(sat):
        return
    sat = np.asarray(sat).astype(bool)
    t = run.series["time"][: len(sat)]
    labelled = False
    for j, ax in enumerate(axes[: sat.shape[1]]):
        if sat[:, j].any():
            ax.fill_between(
                t,
                0.05 * k,
                0.05 * (k + 1),
                where=sat[:, j],
                transform=ax.get_xaxis_transform(),
                color=style.color,
                alpha=0.8,
                lw=0,
                step="mid",
                label=None if labelled else label,
                rasterized=dense(t),
                gid="saturated",
            )
            labelled = True


def bound_figure(run: RunData, name: str, options: FigureOptions = DEFAULT_OPTIONS) -> Any:
    """Figure: bound band [lower, upper] (N·m) per joint with the true perturbation inside.

    Samples where the true perturbation leaves the band are marked with red
    crosses, by exactly the test of the ``bound_soundness`` metric
    (`robctl.metrics.inside_bound`, its rounding slack included): the marks
    and the title's fraction of sound samples (`robctl.metrics.bound_metrics`,
    over all samples) never disagree.
    """
    s = run.series
    n = _n_joints(run)
    t, true, lower, upper = thin(s["time"], s["perturbation/true"], s["perturbation/lower"], s["perturbation/upper"])
    outside = np.isfinite(true) & ~inside_bound(true, lower, upper)
    with styled(options):
        fig, axes = new_figure(n, height=1.6, options=options)
        for j, ax in enumerate(axes):
            ax.fill_between(
                t,
                lower[:, j],
                upper[:, j],
                color=PALETTE[0],
                alpha=0.25,
                lw=0,
                label="bound [lower, upper]",
                rasterized=dense(t),
            )
            ax.plot(t, true[:, j], color="k", lw=0.8, label="true perturbation", rasterized=dense(t))
            if outside[:, j].any():
                ax.plot(
                    t[outside[:, j]], true[outside[:, j], j], "x", color=PALETTE[1], ms=3, label="outside the bound"
                )
        sound = bound_metrics(s["perturbation/true"], s["perturbation/lower"], s["perturbation/upper"]).get(
            "bound_soundness", float("nan")
        )
        label_joint_axes(
            axes,
            run,
            n,
            "w",
            "N·m",
            f"{name}: online perturbation bound (sound on {format_fraction(sound)} of samples)",
            options=options,
        )
    return fig


def _diverged(run: RunData) -> bool:
    return str(run.attrs.get("status", "")) == RunStatus.DIVERGED


def _ultimate(run: RunData) -> tuple[str, np.ndarray, float, str] | None:
    """(signal name, its series, the bound, the unit) of a run whose controller declares an ultimate bound."""
    s = run.summary
    name = s.get("ultimate_signal")
    if not isinstance(name, str) or not name or f"controller/{name}" not in run.series:
        return None
    bound = s.get("ultimate_bound")
    series = np.asarray(run.series[f"controller/{name}"], dtype=float)
    values = series.reshape(len(series), -1)
    return name, values[:, 0], float(bound) if bound is not None else math.nan, str(s.get("ultimate_unit", ""))


def _epsilon_and_settle(axes: Sequence[Any], run: RunData, options: FigureOptions) -> None:
    """The ε band [0, ε] shaded grey on the ‖e‖ axis and the settle time as a dotted line on every axis."""
    s = run.summary
    eps, settle = s.get("epsilon_rad"), s.get("settle_time_s")
    fonts = options.fonts
    if isinstance(eps, (int, float)) and math.isfinite(eps) and eps > 0:
        axes[0].axhspan(
            1e-300 if options.log_y else 0.0, float(eps), color="0.85", lw=0, zorder=0.5, gid="epsilon-band"
        )
        axes[0].annotate(
            f"ε = {float(eps):.3g} {joint_units_text('rad', run.joint_types)}",
            xy=(1.0, float(eps)),
            xycoords=("axes fraction", "data"),
            xytext=(-2, 1),
            textcoords="offset points",
            ha="right",
            va="bottom",
            fontsize=fonts["note"],
            color="0.35",
            annotation_clip=False,
        )
    time = run.series.get("time")
    end = float(time[-1]) if time is not None and len(time) else math.inf
    if isinstance(settle, (int, float)) and math.isfinite(settle) and 0 < settle <= end:  # within the run
        for ax in axes:
            ax.axvline(float(settle), color="0.4", ls=":", lw=0.8, zorder=0.6, gid="settle-time")
        axes[0].annotate(
            f"settle {float(settle):.3g} s",
            xy=(float(settle), 1.0),
            xycoords=("data", "axes fraction"),
            xytext=(2, -2),
            textcoords="offset points",
            ha="left",
            va="top",
            fontsize=fonts["note"],
            color="0.35",
        )


def _error(run: RunData) -> tuple[np.ndarray, np.ndarray]:
    rows = min(len(run.series["time"]), len(run.series["q_des"]), len(run.series["q"]))
    return run.series["time"][:rows], run.series["q_des"][:rows] - run.series["q"][:rows]


def _n_joints(run: RunData) -> int:
    return int(run.attrs.get("n_joints", run.series["q"].shape[1]))
