"""Run metrics: tracking, effort, chattering, timing. Pure functions of logged arrays.

Every metric name carries its unit (``_rad``, ``_Nm``, ``_s``…); `METRIC_INFO`
describes them for tables and ``robctl compare``. A metric over a window the
run never reached (the "after settling" ones of a run that ended before
``settle_time``) is NaN — "—" in tables, null in JSON — never computed from
other samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np


@dataclass(frozen=True)
class MetricInfo:
    """How a metric is shown: label, unit, and whether lower is better.

    ``unit_key`` names the summary entry that holds the unit when it depends
    on the run (the ultimate bound's signal); ``unit`` is then empty.
    """

    label: str
    unit: str
    lower_is_better: bool = True
    unit_key: str = ""


METRIC_INFO: dict[str, MetricInfo] = {
    "rms_error_rad": MetricInfo("RMS ‖e‖", "rad"),
    "rms_error_per_joint_rad": MetricInfo("RMS |e_i| per joint", "rad"),
    "max_error_rad": MetricInfo("max ‖e‖", "rad"),
    "max_abs_error_per_joint_rad": MetricInfo("max |e_i| per joint", "rad"),
    "rms_error_settled_rad": MetricInfo("RMS ‖e‖ after settling", "rad"),
    "max_error_settled_rad": MetricInfo("max ‖e‖ after settling", "rad"),
    "final_error_rad": MetricInfo("final ‖e‖", "rad"),
    "epsilon_rad": MetricInfo("ε (ball radius, a setting)", "rad"),
    "settle_time_s": MetricInfo("settling time (a setting)", "s"),
    "time_to_epsilon_s": MetricInfo("time to stay in ε-ball", "s"),
    "within_epsilon_settled": MetricInfo("‖e‖ < ε after settling", "fraction", lower_is_better=False),
    "rms_torque_Nm": MetricInfo("RMS torque per joint", "N·m"),
    "max_torque_Nm": MetricInfo("max |torque| per joint", "N·m"),
    "saturation_fraction": MetricInfo("saturated samples", "fraction"),
    "chattering_Nm_per_s": MetricInfo("command total variation per second", "N·m/s"),
    "step_time_median_us": MetricInfo("controller step, median", "µs"),
    "step_time_p99_us": MetricInfo("controller step, p99", "µs"),
    "realtime_factor": MetricInfo("simulated s per wall s", "×", lower_is_better=False),
    "simulated_time_s": MetricInfo("simulated time", "s", lower_is_better=False),
    "diverged_at_s": MetricInfo("diverged at", "s", lower_is_better=False),
    "rms_current_A": MetricInfo("RMS armature current per joint", "A"),
    "max_current_A": MetricInfo("max |armature current| per joint", "A"),
    "rms_voltage_V": MetricInfo("RMS armature voltage per joint", "V"),
    "max_voltage_V": MetricInfo("max |armature voltage| per joint", "V"),
    "voltage_chattering_V_per_s": MetricInfo("voltage command total variation per second", "V/s"),
    "ultimate_signal": MetricInfo("signal with an ultimate bound", ""),
    "ultimate_bound": MetricInfo("its ultimate bound (theory)", "", unit_key="ultimate_unit"),
    "ultimate_observed": MetricInfo("its max after settling", "", unit_key="ultimate_unit"),
    "ultimate_within_bound": MetricInfo("observed ≤ theoretical ultimate bound", "", lower_is_better=False),
    "bound_soundness": MetricInfo("samples with true perturbation in bound", "fraction", lower_is_better=False),
    "bound_conservatism": MetricInfo("bound width / (2|true|), median", "×"),
    "bound_width_median_Nm": MetricInfo("bound width, median", "N·m"),
    "bound_method": MetricInfo("perturbation bound method", ""),
    "bound_guaranteed": MetricInfo("bound is a guarantee (not sampling)", "", lower_is_better=False),
    "state_box_inside": MetricInfo("true (q, q̇) in the constants' state box", "fraction",
                                   lower_is_better=False),
}


def metric_unit(key: str, summaries: Sequence[Mapping[str, Any]] = ()) -> str:
    """The unit of metric ``key`` (`METRIC_INFO`); a run-dependent unit is read from the summaries.

    Distinct run-dependent units (two controllers bounding different signals)
    are joined with " / ".
    """
    info = METRIC_INFO.get(key)
    if info is None:
        return ""
    if not info.unit_key:
        return info.unit
    return " / ".join(dict.fromkeys(str(s[info.unit_key]) for s in summaries if s.get(info.unit_key)))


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


def tracking_metrics(time: np.ndarray, e: np.ndarray, settle_time: float,
                     epsilon: float) -> dict[str, float]:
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


def effort_metrics(time: np.ndarray, tau: np.ndarray, command: np.ndarray,
                   saturated: np.ndarray) -> dict[str, object]:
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


def electrical_metrics(time: np.ndarray, voltage: np.ndarray, command: np.ndarray,
                       current: np.ndarray) -> dict[str, object]:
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


def bound_metrics(true: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> dict[str, float]:
    """Soundness and conservatism of a logged perturbation bound, arrays (N, n) N·m.

    ``bound_soundness`` is the fraction of samples where every component of
    the true perturbation lies in [lower, upper] (1e-9 relative slack);
    ``bound_conservatism`` the median over samples and joints of
    (upper − lower) / (2 |true| + 1e-6 N·m).
    """
    if len(true) == 0:
        return {}
    slack = 1e-9 * (np.abs(lower) + np.abs(upper)) + 1e-12
    inside = np.all((true >= lower - slack) & (true <= upper + slack), axis=1)
    width = upper - lower
    return {
        "bound_soundness": float(inside.mean()),
        "bound_conservatism": float(np.median(width / (2 * np.abs(true) + 1e-6))),
        "bound_width_median_Nm": float(np.median(width)),
    }


def ultimate_metrics(name: str, time: np.ndarray, signal: np.ndarray, settle_time: float,
                     bound: float, unit: str = "") -> dict[str, object]:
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
