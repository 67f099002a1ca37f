"""Campaign statistics: per group (controller and setting), over the campaign's plants."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..comparison import best_index, scalar_score
from ..metrics import METRICS, Campaign, campaign_metrics
from ..status import FAILED, PENDING, RunStatus

TIMING_METRICS = frozenset({"step_time_median_us", "step_time_p99_us", "realtime_factor"})
"""Metrics that depend on the machine and its load (not reproducible between executions)."""

AGGREGATE_METRICS = tuple(m.key for m in campaign_metrics(Campaign.STATS))
"""Metrics summarised over plants (median, p95, worst; the registry's `Campaign.STATS` ones); per-joint ones by
their largest joint."""


def aggregate(records: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Statistics per group (controller and setting) over the campaign's plants.

    For each metric of `AGGREGATE_METRICS`, over the runs that completed
    (status ``ok``): the median, the 95th percentile on the bad side (5th
    for a metric where higher is better) and the worst value. Counts: runs,
    ``ok``, ``diverged``, ``failed`` (error or interrupted), ``pending``,
    ``guaranteed``: completed runs that check a guarantee, and ``violated``:
    completed runs that broke one — a guaranteed (not ``sampling``) bound
    that was not sound on every sample (``bound_soundness < 1``), or an
    observed ultimate bound above the theoretical one
    (``ultimate_within_bound`` false).
    """
    groups: dict[str, list[dict[str, Any]]] = {}
    for r in records:
        groups.setdefault(r["group"], []).append(r)
    rows = []
    for group, members in groups.items():
        ok = [r for r in members if r["status"] == RunStatus.OK]
        row: dict[str, Any] = {
            "group": group,
            "controller": members[0]["controller"],
            "runs": len(members),
            "ok": len(ok),
            "diverged": sum(r["status"] == RunStatus.DIVERGED for r in members),
            "failed": sum(r["status"] in FAILED for r in members),
            "pending": sum(r["status"] == PENDING for r in members),
            "guaranteed": sum(_has_guarantee(r) for r in ok),
            "violated": sum(_violated(r) for r in ok),
            "stats": {},
        }
        for key in AGGREGATE_METRICS:
            values = np.array([scalar_score(r["metrics"].get(key)) for r in ok], dtype=float)
            values = values[np.isfinite(values)]
            if values.size:
                row["stats"][key] = _stats(values, _lower_is_better(key))
        rows.append(row)
    return rows


def _has_guarantee(record: dict[str, Any]) -> bool:
    """The run checks a guaranteed (not sampled) bound or a theoretical ultimate bound."""
    metrics = record["metrics"]
    guaranteed_bound = metrics.get("bound_guaranteed") is not False and "bound_soundness" in metrics
    return guaranteed_bound or "ultimate_within_bound" in metrics


def _violated(record: dict[str, Any]) -> bool:
    """A guaranteed bound was unsound on some sample, or the theoretical ultimate bound was exceeded."""
    metrics = record["metrics"]
    soundness = metrics.get("bound_soundness")
    unsound = metrics.get("bound_guaranteed") is not False and soundness is not None and soundness < 1.0
    return unsound or metrics.get("ultimate_within_bound") is False


def _lower_is_better(key: str) -> bool:
    info = METRICS.get(key)
    return info.lower_is_better if info else True


def _stats(values: np.ndarray, lower_is_better: bool) -> dict[str, float]:
    return {
        "median": float(np.median(values)),
        "p95": float(np.percentile(values, 95 if lower_is_better else 5)),
        "worst": float(values.max() if lower_is_better else values.min()),
        "n": int(values.size),
    }


def best_groups(rows: Sequence[dict[str, Any]], key: str, stat: str) -> int | None:
    """Index of the group with the best ``stat`` of metric ``key`` (None if no contest)."""
    values = [r["stats"].get(key, {}).get(stat) for r in rows]
    return best_index(values, _lower_is_better(key))


def deterministic_metrics(metrics: dict[str, Any]) -> dict[str, Any]:
    """A run's metrics without the timing ones (`TIMING_METRICS`), for reproducibility checks."""
    return {k: v for k, v in metrics.items() if k not in TIMING_METRICS}


def flat_rows(records: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Records with their metrics flattened in (for plots and tables)."""
    return [{**{k: v for k, v in r.items() if k != "metrics"}, **r.get("metrics", {})} for r in records]
