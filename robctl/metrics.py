"""Run metrics: tracking, effort, chattering, timing. Pure functions of logged arrays.

Every metric name carries its unit (``_rad``, ``_Nm``, ``_s``…); the registry
`METRICS` describes every summary entry (label, unit, which way is better,
where it is shown, how a campaign uses it) for the tables, ``robctl
compare``, campaigns, plots and reports. A metric over a window the
run never reached (the "after settling" ones of a run that ended before
``settle_time``) is NaN — "—" in tables, null in JSON — never computed from
other samples.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np

from .units import joint_unit, joint_units_text


class Better(str, Enum):
    """Which way a metric is better: `LOWER`, `HIGHER`, or `NONE` (a setting, a text, a flag: never ranked)."""

    LOWER = "lower"
    HIGHER = "higher"
    NONE = "none"

    __str__ = str.__str__
    __format__ = str.__format__


class Shown(str, Enum):
    """Where a summary entry is shown.

    `ROW`: a row of a run's summary table and of ``robctl compare`` (and a
    ``--metric`` name); `SUMMARY`: a row of a run's summary table only (a
    description, not compared); `HIDDEN`: no row (it is a column header, the
    status row, or the unit of another entry).
    """

    ROW = "row"
    SUMMARY = "summary"
    HIDDEN = "hidden"

    __str__ = str.__str__
    __format__ = str.__format__


class Campaign(str, Enum):
    """How a campaign uses a metric; each level includes the ones before it.

    `NONE`: not at all; `STATS`: its statistics over the plants (median,
    p95, worst) are computed (``campaign.json`` ``aggregate``, the report
    page); `TABLE`: also a row of the aggregate table ``robctl run --plants``
    prints; `PLOT`: also a panel of the distributions plot
    (``campaign_errors.png``, the report page).
    """

    NONE = "none"
    STATS = "stats"
    TABLE = "table"
    PLOT = "plot"

    __str__ = str.__str__
    __format__ = str.__format__


_CAMPAIGN_LEVEL = {Campaign.NONE: 0, Campaign.STATS: 1, Campaign.TABLE: 2, Campaign.PLOT: 3}


@dataclass(frozen=True)
class MetricInfo:
    """One entry of the metric registry `METRICS`.

    Attributes
    ----------
    key : str
        The summary key (``rms_error_rad``): HDF5 ``/summary`` attribute, ``--json`` key, ``--metric`` name.
    label : str
        Row label in tables.
    unit : str
        Its unit (SI); empty for a text, a flag, or a run-dependent unit (``unit_key``).
    better : Better
        Whether lower or higher is better (`Better.NONE`: never ranked).
    shown : Shown
        Row of the summary and compare tables, of the summary table only, or none.
    campaign : Campaign
        Whether a campaign aggregates it, tabulates it, plots it.
    campaign_order : int
        Position in the campaign table and plot (ties keep registry order).
    campaign_label : str
        Shorter label in the campaign table (empty: ``label``).
    unit_key : str
        The summary entry that holds the unit when it depends on the run
        (the ultimate bound's signal); ``unit`` is then empty.
    per_joint_unit : bool
        ``unit`` is a revolute joint's (rad, N·m): a prismatic joint's value
        is in m, N (`robctl.units.joint_unit`), and a value mixing joints of
        both kinds in both (`metric_unit`, ``"rad, m"``).
    """

    key: str
    label: str
    unit: str
    better: Better = Better.LOWER
    shown: Shown = Shown.ROW
    campaign: Campaign = Campaign.NONE
    campaign_order: int = 0
    campaign_label: str = ""
    unit_key: str = ""
    per_joint_unit: bool = False

    @property
    def lower_is_better(self) -> bool:
        """True unless higher is better (`Better.NONE` is never ranked: see `ranked`)."""
        return self.better is not Better.HIGHER

    @property
    def ranked(self) -> bool:
        """Whether tables mark the best value (a direction is known)."""
        return self.better is not Better.NONE

    @property
    def short_label(self) -> str:
        """The campaign table's label."""
        return self.campaign_label or self.label


def _registry(*entries: MetricInfo) -> dict[str, MetricInfo]:
    return {m.key: m for m in entries}


_L, _H, _N = Better.LOWER, Better.HIGHER, Better.NONE

METRICS: dict[str, MetricInfo] = _registry(
    # descriptions of the run (no rows of the metrics tables)
    MetricInfo("status", "status", "", _N, Shown.HIDDEN),
    MetricInfo("controller", "controller", "", _N, Shown.HIDDEN),
    MetricInfo("plant_in_set", "true plant inside the uncertainty set", "", _N, Shown.HIDDEN),
    MetricInfo("joint_types", "URDF type of each joint (robots with a prismatic joint)", "", _N, Shown.HIDDEN),
    # tracking (robctl.metrics.tracking_metrics)
    MetricInfo("rms_error_rad", "RMS ‖e‖", "rad", campaign=Campaign.PLOT, campaign_order=1, per_joint_unit=True),
    MetricInfo("rms_error_per_joint_rad", "RMS |e_i| per joint", "rad", per_joint_unit=True),
    MetricInfo("max_error_rad", "max ‖e‖", "rad", campaign=Campaign.PLOT, campaign_order=3, per_joint_unit=True),
    MetricInfo("max_abs_error_per_joint_rad", "max |e_i| per joint", "rad", per_joint_unit=True),
    MetricInfo("rms_error_settled_rad", "RMS ‖e‖ after settling", "rad", per_joint_unit=True),
    MetricInfo(
        "max_error_settled_rad",
        "max ‖e‖ after settling",
        "rad",
        campaign=Campaign.PLOT,
        campaign_order=2,
        per_joint_unit=True,
    ),
    MetricInfo("final_error_rad", "final ‖e‖", "rad", campaign=Campaign.STATS, per_joint_unit=True),
    MetricInfo("epsilon_rad", "ε (ball radius, a setting)", "rad", _N, per_joint_unit=True),
    MetricInfo("settle_time_s", "settling time (a setting)", "s", _N),
    MetricInfo("time_to_epsilon_s", "time to stay in ε-ball", "s"),
    MetricInfo("within_epsilon_settled", "‖e‖ < ε after settling", "fraction", _H),
    # effort
    MetricInfo("rms_torque_Nm", "RMS torque per joint", "N·m", per_joint_unit=True),
    MetricInfo(
        "max_torque_Nm",
        "max |torque| per joint",
        "N·m",
        campaign=Campaign.TABLE,
        campaign_order=4,
        campaign_label="max |τ| (worst joint)",
        per_joint_unit=True,
    ),
    MetricInfo("saturation_fraction", "saturated samples", "fraction"),
    MetricInfo(
        "chattering_Nm_per_s",
        "command total variation per second",
        "N·m/s",
        campaign=Campaign.TABLE,
        campaign_order=5,
        campaign_label="chattering",
        per_joint_unit=True,
    ),
    # timing
    MetricInfo("step_time_median_us", "controller step, median", "µs"),
    MetricInfo("step_time_p99_us", "controller step, p99", "µs"),
    MetricInfo("realtime_factor", "simulated s per wall s", "×", _H),
    MetricInfo("simulated_time_s", "simulated time", "s", _H),
    MetricInfo("diverged_at_s", "diverged at", "s", _H),
    # motor-driven robots
    MetricInfo("rms_current_A", "RMS armature current per joint", "A"),
    MetricInfo("max_current_A", "max |armature current| per joint", "A"),
    MetricInfo("rms_voltage_V", "RMS armature voltage per joint", "V"),
    MetricInfo("max_voltage_V", "max |armature voltage| per joint", "V"),
    MetricInfo("voltage_chattering_V_per_s", "voltage command total variation per second", "V/s"),
    # ultimate bound (theory against observation)
    MetricInfo("ultimate_signal", "signal with an ultimate bound", "", _N),
    MetricInfo("ultimate_unit", "unit of the ultimate-bound signal", "", _N, Shown.HIDDEN),
    MetricInfo("ultimate_bound", "its ultimate bound (theory)", "", unit_key="ultimate_unit"),
    MetricInfo("ultimate_observed", "its max after settling", "", unit_key="ultimate_unit"),
    MetricInfo("ultimate_within_bound", "observed ≤ theoretical ultimate bound", "", _H),
    # perturbation bounds
    MetricInfo(
        "bound_soundness",
        "samples with true perturbation in bound",
        "fraction",
        _H,
        campaign=Campaign.TABLE,
        campaign_order=6,
        campaign_label="bound soundness",
    ),
    MetricInfo(
        "bound_conservatism",
        "bound width / (2|true|), median",
        "×",
        campaign=Campaign.TABLE,
        campaign_order=7,
        campaign_label="bound conservatism",
    ),
    MetricInfo("bound_width_median_Nm", "bound width, median", "N·m", per_joint_unit=True),
    MetricInfo("bound_method", "perturbation bound method", "", _N, Shown.SUMMARY),
    MetricInfo("bound_guaranteed", "bound is a guarantee (not sampling)", "", _H),
    MetricInfo("state_box_inside", "true (q, q̇) in the constants' state box", "fraction", _H),
)
"""The metric registry: every summary entry robctl writes, in table order.

The summary tables, ``robctl compare``, the campaign statistics, table and
plot, the report page and ``make_readme.py`` all read it. A summary key not
listed (a plugin's, a ``const.*`` constant) is a row labelled by its key,
never ranked.
"""


def shown_in_summary(key: str) -> bool:
    """Whether ``key`` is a row of a run's summary table (unknown keys are)."""
    info = METRICS.get(key)
    return info is None or info.shown is not Shown.HIDDEN


def is_compared(key: str) -> bool:
    """Whether ``key`` is a row of ``robctl compare`` (unknown keys are; descriptions are not)."""
    info = METRICS.get(key)
    return info is None or info.shown is Shown.ROW


def compared_names() -> list[str]:
    """The registry's ``--metric`` names, in table order."""
    return [k for k, m in METRICS.items() if m.shown is Shown.ROW]


def campaign_metrics(level: Campaign = Campaign.STATS) -> list[MetricInfo]:
    """The metrics a campaign uses at ``level`` or above.

    `Campaign.STATS` (the aggregated ones) in registry order, the order of
    ``campaign.json``'s statistics; `Campaign.TABLE` and `Campaign.PLOT`
    in ``campaign_order``, the order of the campaign table and plot.
    """
    chosen = [m for m in METRICS.values() if _CAMPAIGN_LEVEL[m.campaign] >= _CAMPAIGN_LEVEL[level]]
    if level is Campaign.STATS:
        return chosen
    return sorted(chosen, key=lambda m: m.campaign_order)


def metric_unit(key: str, summaries: Sequence[Mapping[str, Any]] = ()) -> str:
    """The unit of metric ``key`` (`METRICS`); a run-dependent unit is read from the summaries.

    Distinct run-dependent units (two controllers bounding different signals)
    are joined with " / ". A joint quantity (`MetricInfo.per_joint_unit`) of
    runs whose summaries give ``joint_types`` (a robot with a prismatic
    joint) has each joint kind's unit, ``"rad, m"`` (`metric_joint_units` per joint).
    """
    info = METRICS.get(key)
    if info is None:
        return ""
    if info.per_joint_unit:
        types = [t for s in summaries for t in (s.get("joint_types") or [])]
        return joint_units_text(info.unit, types) if types else info.unit
    if not info.unit_key:
        return info.unit
    return " / ".join(dict.fromkeys(str(s[info.unit_key]) for s in summaries if s.get(info.unit_key)))


def metric_joint_units(key: str, summaries: Sequence[Mapping[str, Any]] = ()) -> list[str]:
    """The unit of each joint's component of metric ``key``: empty unless the runs give ``joint_types``.

    Only for a joint quantity (`MetricInfo.per_joint_unit`) of a robot with
    a prismatic joint (its summary's hidden ``joint_types``): ``["rad", "m"]``.
    """
    info = METRICS.get(key)
    types = next((list(s["joint_types"]) for s in summaries if s.get("joint_types")), [])
    if info is None or not info.per_joint_unit or not types:
        return []
    return [joint_unit(info.unit, t) for t in types]


def format_value(value: Any) -> str:
    """Compact, unit-free text of a metric value (scalars and per-joint arrays); None is "—"."""
    if value is None:
        return "—"
    if isinstance(value, (list, tuple, np.ndarray)):
        arr = np.asarray(value, dtype=float).ravel()
        return "[" + ", ".join(format_value(float(v)) for v in arr) + "]"
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if math.isnan(v):
            return "—"
        if v == 0:
            return "0"
        return f"{v:.4g}" if 1e-3 <= abs(v) < 1e5 else f"{v:.3e}"
    return str(value)


def format_fraction(value: Any, count: int | None = None, total: int | None = None) -> str:
    """A fraction of samples as text: a percentage of `format_value`'s 4 significant figures, with the counts.

    The one format of fractions and counts in the terminal, the HTML pages
    and the figures: ``9593/9594 (99.99%)``, ``9594/9594 (100%)`` with
    ``count`` and ``total``, ``99.99%`` without. A fraction below 1 never
    prints as ``100%`` (``>99.99%``) and one above 0 never as ``0%``
    (``<0.01%``), so the text never contradicts the counts; None or NaN is "—".

    Parameters
    ----------
    value : float or None
        The fraction, in [0, 1] (1: every sample).
    count, total : int, optional
        The samples counted and all samples (both or neither).
    """
    if value is None or isinstance(value, bool) or not np.isfinite(float(value)):
        text = "—"
    else:
        v = float(value)
        text = f"{100.0 * v:.4g}%"
        if 0.0 < v < 1.0 and float(text[:-1]) >= 100.0:
            text = ">99.99%"
        elif 0.0 < v < 1.0 and float(text[:-1]) < 0.01:
            text = "<0.01%"
    if count is None or total is None:
        return text
    return f"{int(count)}/{int(total)} ({text})"


def tracking_metrics(time: np.ndarray, e: np.ndarray, settle_time: float, epsilon: float) -> dict[str, float]:
    """Error metrics from time (N,) s and tracking error e (N, n) rad.

    The norms ‖e‖ (``rms_error_rad``, ``max_error_rad``…) sit beside the
    per-joint figures ``rms_error_per_joint_rad`` and
    ``max_abs_error_per_joint_rad`` ((n,): RMS and max over time of |e_i|,
    the figure seed 003 §5 reports as "the maximum error … for the three joints").
    ``time_to_epsilon_s`` is the first time after which ‖e‖ stays below
    ``epsilon`` (rad) until the end (NaN if it never does). The "settled"
    metrics, over ``time >= settle_time`` s, are NaN if no sample is there.
    """
    if len(time) == 0:
        return {}
    norm = np.linalg.norm(e, axis=1)
    settled = _after(time, norm, settle_time)
    outside = np.flatnonzero(norm >= epsilon)
    if outside.size == 0:
        t_eps = float(time[0])
    elif outside[-1] + 1 < len(time):
        t_eps = float(time[outside[-1] + 1])
    else:
        t_eps = float("nan")
    reached = settled.size > 0
    return {
        "rms_error_rad": _rms(norm),
        "rms_error_per_joint_rad": _rms_per_joint(e),
        "max_error_rad": float(norm.max()),
        "max_abs_error_per_joint_rad": np.abs(e).max(axis=0),
        "rms_error_settled_rad": _rms(settled) if reached else math.nan,
        "max_error_settled_rad": float(settled.max()) if reached else math.nan,
        "final_error_rad": float(norm[-1]),
        "epsilon_rad": float(epsilon),
        "settle_time_s": float(settle_time),
        "time_to_epsilon_s": t_eps,
        "within_epsilon_settled": float(np.mean(settled < epsilon)) if reached else math.nan,
    }


def effort_metrics(time: np.ndarray, tau: np.ndarray, command: np.ndarray, saturated: np.ndarray) -> dict[str, object]:
    """Torque metrics from applied torque tau (N, n), command (N, n), saturated (N, n) bool.

    Chattering is the total variation of the command per second of run,
    summed over joints (N·m/s).
    """
    if len(time) == 0:
        return {}
    return {
        "rms_torque_Nm": _rms_per_joint(tau),
        "max_torque_Nm": np.abs(tau).max(axis=0),
        "saturation_fraction": float(np.mean(np.any(saturated, axis=1))),
        "chattering_Nm_per_s": _variation_rate(time, command),
    }


def electrical_metrics(
    time: np.ndarray, voltage: np.ndarray, command: np.ndarray, current: np.ndarray
) -> dict[str, object]:
    """Motor metrics from applied voltage (N, n) V, commanded voltage (N, n) V, current (N, n) A.

    Per joint RMS and max of |I| and |v| (applied, after saturation); the
    chattering is the total variation of the commanded voltage per second,
    summed over joints (V/s).
    """
    if len(time) == 0:
        return {}
    return {
        "rms_current_A": _rms_per_joint(current),
        "max_current_A": np.abs(current).max(axis=0),
        "rms_voltage_V": _rms_per_joint(voltage),
        "max_voltage_V": np.abs(voltage).max(axis=0),
        "voltage_chattering_V_per_s": _variation_rate(time, command),
    }


def timing_metrics(step_time_s: np.ndarray, simulated_s: float, wall_s: float) -> dict[str, float]:
    """Controller step-time percentiles (µs) and the real-time factor."""
    if len(step_time_s) == 0:
        return {"simulated_time_s": simulated_s}
    return {
        "step_time_median_us": float(np.median(step_time_s) * 1e6),
        "step_time_p99_us": float(np.percentile(step_time_s, 99) * 1e6),
        "realtime_factor": simulated_s / max(wall_s, 1e-12),
        "simulated_time_s": simulated_s,
    }


BOUND_RELATIVE_SLACK = 1e-9
"""Relative slack of `inside_bound` (of |lower| + |upper|): rounding in the bound's evaluation."""
BOUND_ABSOLUTE_SLACK = 1e-12
"""Absolute slack of `inside_bound`, N·m."""


def inside_bound(true: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Where the true perturbation lies in [lower, upper], up to rounding: bool array, shape of ``true``.

    The one tolerance of robctl's soundness check, shared by `bound_metrics`
    (``bound_soundness``) and the bound plot's "outside the bound" marks
    (`robctl.plots.bound_figure`): a component is inside when
    ``lower - slack <= true <= upper + slack`` with
    ``slack = 1e-9 (|lower| + |upper|) + 1e-12`` N·m. A vertex plant sits on
    the bound's edge and its perturbation lands a few ulps outside; that is
    rounding, not a violation. A NaN component is not inside.

    Parameters
    ----------
    true, lower, upper : ndarray, shape (N, n)
        The logged perturbation and its bound, N·m.

    Returns
    -------
    ndarray of bool, shape (N, n)
    """
    slack = BOUND_RELATIVE_SLACK * (np.abs(lower) + np.abs(upper)) + BOUND_ABSOLUTE_SLACK
    return (true >= lower - slack) & (true <= upper + slack)


def bound_metrics(true: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> dict[str, float]:
    """Soundness and conservatism of a logged perturbation bound, arrays (N, n) N·m.

    ``bound_soundness`` is the fraction of samples where every component of
    the true perturbation lies in [lower, upper] (`inside_bound`'s slack);
    ``bound_conservatism`` the median over samples and joints of
    (upper − lower) / (2 |true| + 1e-6 N·m).
    """
    if len(true) == 0:
        return {}
    inside = np.all(inside_bound(true, lower, upper), axis=1)
    width = upper - lower
    return {
        "bound_soundness": float(inside.mean()),
        "bound_conservatism": float(np.median(width / (2 * np.abs(true) + 1e-6))),
        "bound_width_median_Nm": float(np.median(width)),
    }


def ultimate_metrics(
    name: str, time: np.ndarray, signal: np.ndarray, settle_time: float, bound: float, unit: str = ""
) -> dict[str, object]:
    """A theoretical ultimate bound next to the observed one.

    ``signal`` (N,) is the logged scalar ``name`` (unit ``unit``) the theory
    bounds ultimately (e.g. ‖r‖ of seed 001 §III-B); the observed value is its
    maximum over ``time >= settle_time`` s (NaN, and so is the verdict, if the
    run ended before).
    """
    if len(time) == 0:
        return {}
    settled = _after(time, signal, settle_time)
    head = {"ultimate_signal": name, "ultimate_unit": unit, "ultimate_bound": float(bound)}
    if settled.size == 0:
        return {**head, "ultimate_observed": math.nan, "ultimate_within_bound": math.nan}
    observed = float(np.max(settled))
    return {**head, "ultimate_observed": observed, "ultimate_within_bound": bool(observed <= bound)}


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def _rms_per_joint(x: np.ndarray) -> np.ndarray:
    """RMS over time of x (N, n): (n,)."""
    return np.sqrt(np.mean(x**2, axis=0))


def _after(time: np.ndarray, x: np.ndarray, settle_time: float) -> np.ndarray:
    """The samples of x (N, ...) at ``time >= settle_time`` s (none if the run ended before)."""
    return x[time >= settle_time]


def _variation_rate(time: np.ndarray, command: np.ndarray) -> float:
    """Total variation of command (N, n), summed over joints, per second of run (unit of command / s)."""
    span = max(float(time[-1] - time[0]), 1e-12)
    variation = float(np.abs(np.diff(command, axis=0)).sum()) if len(command) > 1 else 0.0
    return variation / span
