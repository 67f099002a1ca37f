"""Rich rendering of run summaries (stderr is for messages, stdout for tables and data).

A summary is shown as a metrics table (one row per metric, its unit in its
own column, one column per run), then the controllers' constants grouped
per controller beneath it. No number is ever cut: every value is printed
whole with `format_value` (4 significant figures, the same as the HTML
report and the README tables), a per-joint value as labelled sub-rows (one
row per joint, so joint 4 reads across), and a table wider than the
terminal is split into pages of run columns, each page repeating the
metric and unit columns (`paged_tables`). Metric labels may wrap; numbers
and column headers never do.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from rich import box
from rich.console import Group, RenderableType
from rich.table import Table
from rich.text import Text

from ..metrics import METRICS, format_value, metric_joint_units, metric_unit, shown_in_summary
from ..status import status_color

__all__ = [
    "format_compact",
    "format_value",
    "paged_tables",
    "row_label_unit",
    "shown_in_summary",
    "summary_table",
    "terminal_width",
    "value_rows",
]

IDENTIFIED_NOTE = (
    "the plant is outside an identified set. Reachset conformance (seed 001 §III-C) asks the set "
    "to contain every measured torque, not the true parameters, so a true plant outside the "
    "parameter set is expected and not by itself a failure: the containment on training and "
    "validation data (above) is the check."
)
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


def row_label_unit(
    key: str, units: Sequence[dict[str, str]] = (), summaries: Sequence[dict[str, Any]] = ()
) -> tuple[str, str]:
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


def terminal_width(console: Any = None) -> int:
    """The width tables are laid out for: the console's (``out_console`` by default), which reads ``COLUMNS``
    and the terminal size when asked, so a table and the print of it agree."""
    if console is None:
        from .common import out_console as console
    return int(console.width)


LABEL_MIN = 18
"""A metric label column narrower than its longest label wraps, down to this width (characters)."""


def _cell_len(cell: Any) -> int:
    return Text(cell).cell_len if isinstance(cell, str) else cell.cell_len if isinstance(cell, Text) else len(str(cell))


def paged_tables(
    title: str,
    key_headers: Sequence[str],
    key_rows: Sequence[Sequence[Any]],
    headers: Sequence[str],
    rows: Sequence[Sequence[Any]],
    width: int,
    sections: Sequence[int] = (),
    key_styles: Sequence[str | None] = (),
    text_rows: Sequence[int] = (),
) -> list[Table]:
    """Tables of ``key`` columns then value columns, split into pages of value columns to fit ``width``.

    Parameters
    ----------
    title : str
        Title of the first page ("(columns i–j of n)" added when paged).
    key_headers : sequence of str
        The columns repeated on every page (metric, unit).
    key_rows, rows : sequence of sequence
        Per row, the key cells and the value cells (str or `rich.text.Text`).
    headers : sequence of str
        The value columns' headers (run names).
    width : int
        Terminal width, characters.
    sections : sequence of int
        Row indices after which a section line is drawn.
    key_styles : sequence of str or None
        Style of each key column.
    text_rows : sequence of int
        Rows of free text (a run's ``reason``) whose value cells wrap
        instead of widening their column.

    Notes
    -----
    Value columns are as wide as their widest cell or header (``text_rows``
    aside) and never wrap or truncate a number; a free-text cell wraps in
    its column, which takes the page's spare width; the first key column
    (labels) wraps down to `LABEL_MIN` (or the longest per-joint sub-row
    label, which never wraps).
    A page holds as many value columns as fit beside the key columns (at
    least one).
    """
    texts = set(text_rows)
    fixed_rows = [r for k, r in enumerate(rows) if k not in texts]
    value_widths = [max([_cell_len(h)] + [_cell_len(r[i]) for r in fixed_rows]) for i, h in enumerate(headers)]
    key_widths = [max([_cell_len(h)] + [_cell_len(r[i]) for r in key_rows]) for i, h in enumerate(key_headers)]
    sub_rows = [_cell_len(r[0]) for r in key_rows if isinstance(r[0], str) and r[0].startswith("  ")]
    floor = max([LABEL_MIN] + sub_rows)  # a joint's sub-row label never wraps
    label_width = min(
        key_widths[0], max(floor, width - sum(key_widths[1:]) - 2 * len(key_widths) - sum(w + 2 for w in value_widths))
    )
    fixed = label_width + sum(w + 2 for w in key_widths[1:])
    pages: list[list[int]] = [[]]
    used = fixed
    for i, w in enumerate(value_widths):
        if pages[-1] and used + w + 2 > width:
            pages.append([])
            used = fixed
        pages[-1].append(i)
        used += w + 2
    tables = []
    for columns in pages:
        heading = title
        if len(pages) > 1:
            heading = f"{title + ' ' if title else ''}(columns {columns[0] + 1}–{columns[-1] + 1} of {len(headers)})"
        table = Table(title=heading or None, title_justify="left", box=box.SIMPLE_HEAD, pad_edge=False, expand=False)
        for k, header in enumerate(key_headers):
            style = key_styles[k] if k < len(key_styles) else None
            if k == 0:
                table.add_column(
                    header, no_wrap=False, max_width=label_width, min_width=min(label_width, 8), style=style
                )
            else:
                table.add_column(header, no_wrap=True, min_width=key_widths[k], style=style)
        wrapping = [i for i in columns if any(_cell_len(rows[k][i]) > value_widths[i] for k in texts)]
        spare = max(0, width - fixed - sum(value_widths[i] + 2 for i in columns)) // max(1, len(wrapping))
        for i in columns:
            table.add_column(
                headers[i],
                justify="right",
                no_wrap=i not in wrapping,
                min_width=value_widths[i],
                max_width=value_widths[i] + spare if i in wrapping else None,
            )
        for r, (keys, values) in enumerate(zip(key_rows, rows)):
            table.add_row(*keys, *[values[i] for i in columns], end_section=r in sections)
        tables.append(table)
    return tables


def value_rows(
    label: str,
    unit: str,
    values: Sequence[Any],
    joint_names: Sequence[str] = (),
    cell: Any = None,
    joint_units: Sequence[str] = (),
) -> list[tuple[list[Any], list[Any]]]:
    """The key cells and value cells of one metric: one row, or a head row and one sub-row per joint.

    A per-joint value (array) gets a row with its label and unit and no
    values, then a row per component, labelled ``  <joint>`` (``joint_names``,
    else ``joint k``). ``cell(i, text, component)`` styles a value cell (run
    ``i``; component None for a scalar row). ``joint_units`` (one per
    component: a robot with a prismatic joint, `robctl.metrics.metric_joint_units`)
    fills the sub-rows' unit cells.
    """
    cell = cell or (lambda i, text, component: text)
    arrays = [np.asarray(v, dtype=float).ravel() if isinstance(v, (list, tuple, np.ndarray)) else None for v in values]
    size = max((a.size for a in arrays if a is not None), default=0)
    if not size:
        return [
            ([label, unit], [cell(i, format_value(v) if v is not None else "", None) for i, v in enumerate(values)])
        ]
    names = list(joint_names) if len(joint_names) == size else [f"joint {j + 1}" for j in range(size)]
    out: list[tuple[list[Any], list[Any]]] = [([label, unit], ["" for _ in values])]
    for j in range(size):
        cells = []
        for i, (v, a) in enumerate(zip(values, arrays)):
            if a is not None and j < a.size:
                cells.append(cell(i, format_value(float(a[j])), j))
            elif a is None and v is not None and j == 0:
                cells.append(cell(i, format_value(v), None))
            else:
                cells.append("")
        out.append(([f"  {names[j]}", joint_units[j] if len(joint_units) == size else ""], cells))
    return out


def summary_table(
    summaries: Sequence[dict[str, Any]],
    names: Sequence[str],
    title: str = "",
    units: Sequence[dict[str, str]] = (),
    identified: bool = False,
    joint_names: Sequence[str] = (),
    width: int | None = None,
    reasons: Sequence[str] = (),
) -> RenderableType:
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
    joint_names : sequence of str
        Labels of the per-joint sub-rows.
    width : int, optional
        Terminal width (default `terminal_width`): wider tables are paged.
    reasons : sequence of str
        Why each run stopped (a diverged run's ``reason``), a row when any is given.
    """
    width = width or terminal_width()
    parts: list[RenderableType] = list(metrics_tables(summaries, names, title, joint_names, width, reasons))
    constants = constants_table(summaries, names, units, joint_names)
    parts += [constants] if constants is not None else []
    if identified and any(not s.get("plant_in_set", True) for s in summaries):
        parts.append(Text.assemble(("note:", "yellow"), f" {IDENTIFIED_NOTE}"))
    return Group(*parts)


def metric_keys(summaries: Sequence[dict[str, Any]]) -> list[str]:
    """The metric rows of the summaries, in first-seen order (constants and hidden entries left out)."""
    keys: list[str] = []
    for s in summaries:
        keys += [k for k in s if k not in keys and shown_in_summary(k) and not k.startswith("const.")]
    return keys


def metrics_tables(
    summaries: Sequence[dict[str, Any]],
    names: Sequence[str],
    title: str = "",
    joint_names: Sequence[str] = (),
    width: int = 80,
    reasons: Sequence[str] = (),
) -> list[Table]:
    """One row per metric (per-joint values as sub-rows) with its unit, one column per run, paged to ``width``."""
    key_rows: list[list[Any]] = [["status", ""]]
    rows: list[list[Any]] = [[_status(s.get("status", "?")) for s in summaries]]
    if any(reasons):
        key_rows.append(["reason", ""])
        rows.append([Text(str(r or "")) for r in reasons] + [""] * (len(summaries) - len(reasons)))
    for key in metric_keys(summaries):
        label, unit = row_label_unit(key, (), summaries)
        for keys, values in value_rows(
            label,
            unit,
            [s.get(key) if key in s else None for s in summaries],
            joint_names,
            joint_units=metric_joint_units(key, summaries),
        ):
            key_rows.append(keys)
            rows.append(values)
    if any(not s.get("plant_in_set", True) for s in summaries):
        key_rows.append([Text("plant outside the uncertainty set", "yellow"), ""])
        rows.append([Text("yes", "yellow") if not s.get("plant_in_set", True) else "no" for s in summaries])
    return paged_tables(
        title,
        ["metric", "unit"],
        key_rows,
        list(names),
        rows,
        width,
        key_styles=[None, "dim"],
        text_rows=[1] if any(reasons) else [],
    )


def metrics_table(summaries: Sequence[dict[str, Any]], names: Sequence[str], title: str = "") -> Table:
    """The first page of `metrics_tables` (one row per metric with its unit, one column per run)."""
    return metrics_tables(summaries, names, title, width=10**6)[0]


def constants_table(
    summaries: Sequence[dict[str, Any]],
    names: Sequence[str],
    units: Sequence[dict[str, str]] = (),
    joint_names: Sequence[str] = (),
) -> Table | None:
    """The controllers' constants, grouped per controller, each with its own unit (None when no run has any).

    A per-joint constant is a row per joint (``  <joint>``) beneath its name.
    """
    groups = [
        (name, [(k, v) for k, v in s.items() if k.startswith("const.")], units[i] if i < len(units) else {})
        for i, (name, s) in enumerate(zip(names, summaries))
    ]
    groups = [g for g in groups if g[1]]
    if not groups:
        return None
    table = Table(title="controller constants", title_justify="left", box=box.SIMPLE_HEAD, pad_edge=False)
    table.add_column("controller", no_wrap=True)
    table.add_column("constant", no_wrap=True)
    table.add_column("unit", style="dim", no_wrap=True)
    table.add_column("value", justify="right", no_wrap=True)
    for name, constants, unit_of in groups:
        lines = []
        for key, value in constants:
            for keys, values in value_rows(key, unit_of.get(key.removeprefix("const."), ""), [value], joint_names):
                lines.append((keys[0], keys[1], values[0]))
        for j, (label, unit, value) in enumerate(lines):
            table.add_row(name if j == 0 else "", label, unit, value, end_section=j == len(lines) - 1)
    return table


def _status(status: str) -> Text:
    return Text(str(status), status_color(status))
