"""Rich rendering of run summaries (stderr is for messages, stdout for tables and data).

A summary is shown as a metrics table (one row per metric, its unit in its
own column, one column per run), then the controllers' constants grouped
per controller beneath it, so that several controllers fit side by side in
a terminal: per-joint values are printed compactly (3 significant digits)
and no cell wraps.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np
from rich import box
from rich.console import Group, RenderableType
from rich.table import Table
from rich.text import Text

from ..metrics import METRICS, format_value, metric_unit, shown_in_summary
from ..status import status_color

__all__ = ["format_compact", "format_value", "row_label_unit", "shown_in_summary", "summary_table"]

IDENTIFIED_NOTE = ("the plant is outside an identified set. Reachset conformance (seed 001 §III-C) asks the set "
                   "to contain every measured torque, not the true parameters, so a true plant outside the "
                   "parameter set is expected and not by itself a failure: the containment on training and "
                   "validation data (above) is the check.")
"""Why "plant outside the uncertainty set" is expected after an ``identification:`` step."""


def format_compact(value: Any) -> str:
    """As `format_value`, but a per-joint array in a narrow form of 3 significant digits.

    ``[318.2, 363.0, 58.31]`` prints as ``318 363 58.3``; values below 0.01
    or from 10⁴ up share one exponent: ``[0.00205, 0.00225, 0.00111]`` prints as
    ``(2.05 2.25 1.11)e-3``. Narrow enough for three controllers of a
    3-joint robot side by side in 120 columns.
    """
    if not isinstance(value, (list, tuple, np.ndarray)):
        return format_value(value)
    arr = np.asarray(value, dtype=float).ravel()
    finite = np.abs(arr[np.isfinite(arr)])
    top = float(finite.max()) if finite.size else 0.0
    if top == 0 or 0.01 <= top < 1e4:
        return " ".join(_short_number(v) for v in arr)
    exponent = int(np.floor(np.log10(top)))
    return "(" + " ".join(_short_number(v / 10.0**exponent) for v in arr) + f")e{exponent}"


def _short_number(v: float) -> str:
    if math.isnan(v):
        return "—"
    return "0" if v == 0 else f"{v:.3g}"


def row_label_unit(key: str, units: Sequence[dict[str, str]] = (),
                   summaries: Sequence[dict[str, Any]] = ()) -> tuple[str, str]:
    """Label and unit of a summary row: the registry `METRICS`, else a ``const.*`` key's declared unit.

    ``units`` holds each run's controller ``constant_units`` (constant name
    → unit); ``summaries`` give run-dependent units (`robctl.metrics.metric_unit`).
    """
    info = METRICS.get(key)
    if info:
        return info.label, metric_unit(key, summaries)
    name = key.removeprefix("const.")
    declared = [u[name] for u in units if key.startswith("const.") and u.get(name)]
    return key, " / ".join(dict.fromkeys(declared))


def summary_table(summaries: Sequence[dict[str, Any]], names: Sequence[str], title: str = "",
                  units: Sequence[dict[str, str]] = (), identified: bool = False) -> RenderableType:
    """The metrics table, then the constants grouped per controller.

    Parameters
    ----------
    summaries : sequence of dict
        One run summary each.
    names : sequence of str
        Column headers (controller names).
    title : str
        Title of the metrics table.
    units : sequence of dict
        Each run's controller ``constant_units``.
    identified : bool
        The uncertainty set was identified (an ``identification:`` step):
        a true plant outside it is explained (`IDENTIFIED_NOTE`).
    """
    metrics = metrics_table(summaries, names, title)
    constants = constants_table(summaries, names, units)
    parts: list[RenderableType] = [metrics] + ([constants] if constants is not None else [])
    if identified and any(not s.get("plant_in_set", True) for s in summaries):
        parts.append(Text.assemble(("note:", "yellow"), f" {IDENTIFIED_NOTE}"))
    return Group(*parts)


def metric_keys(summaries: Sequence[dict[str, Any]]) -> list[str]:
    """The metric rows of the summaries, in first-seen order (constants and hidden entries left out)."""
    keys: list[str] = []
    for s in summaries:
        keys += [k for k in s if k not in keys and shown_in_summary(k) and not k.startswith("const.")]
    return keys


def metrics_table(summaries: Sequence[dict[str, Any]], names: Sequence[str], title: str = "") -> Table:
    """One row per metric with its unit, one column per run; no cell wraps."""
    table = Table(title=title or None, title_justify="left", box=box.SIMPLE_HEAD, pad_edge=False)
    table.add_column("metric", no_wrap=True)
    table.add_column("unit", style="dim", no_wrap=True)
    for name in names:
        table.add_column(name, justify="right")
    table.add_row("status", "", *[_status(s.get("status", "?")) for s in summaries])
    for key in metric_keys(summaries):
        label, unit = row_label_unit(key, (), summaries)
        table.add_row(label, unit, *[format_compact(s[key]) if key in s else "" for s in summaries])
    if any(not s.get("plant_in_set", True) for s in summaries):
        table.add_row(Text("plant outside the uncertainty set", "yellow"), "",
                      *[Text("yes", "yellow") if not s.get("plant_in_set", True) else "no" for s in summaries])
    return table


def constants_table(summaries: Sequence[dict[str, Any]], names: Sequence[str],
                    units: Sequence[dict[str, str]] = ()) -> Table | None:
    """The controllers' constants, grouped per controller (None when no run has any)."""
    groups = [(name, [(k, v) for k, v in s.items() if k.startswith("const.")],
               units[i] if i < len(units) else {}) for i, (name, s) in enumerate(zip(names, summaries))]
    groups = [g for g in groups if g[1]]
    if not groups:
        return None
    table = Table(title="controller constants", title_justify="left", box=box.SIMPLE_HEAD, pad_edge=False)
    for header, justify in (("controller", "left"), ("constant", "left"), ("unit", "left"), ("value", "right")):
        table.add_column(header, justify=justify, style="dim" if header == "unit" else None)  # type: ignore[arg-type]
    for name, constants, unit_of in groups:
        for j, (key, value) in enumerate(constants):
            table.add_row(name if j == 0 else "", key, unit_of.get(key.removeprefix("const."), ""),
                          format_compact(value),
                          end_section=j == len(constants) - 1)
    return table


def _status(status: str) -> Text:
    return Text(str(status), status_color(status))
