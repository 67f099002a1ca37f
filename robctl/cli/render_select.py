"""The terminal table of active identification's tests and its stop line (``run`` and ``identify status``).

Both commands print the same block (`robctl.identification.active.SelectionResult.report`
in a run; `robctl.cli.identify_active.status_report` for a real robot's
tests), so one renderer serves them: one row per test, numbers whole
(`robctl.cli.render.format_value`), a long parameter list wrapping between
its ``name=value`` items, never inside one.
"""

from __future__ import annotations

from typing import Any

from rich.console import Group
from rich.table import Table
from rich.text import Text

from .common import styled
from .render import format_value


def selection_table(block: dict[str, Any], title: str | None = None) -> Group:
    """The tests of a ``select`` block and its stop line.

    Columns: index (0-based), origin (``sobol``, ``bayesian``, ``random``),
    parameters (``name=value``, units in the title), the objective when the
    test ran (the set's worst normalised violation on its samples, > 0
    falsified; "—" before any set), the objective against the current set
    (where the block has it), violated, added (its data joined the training set).
    """
    tests = block.get("tests") or []
    dims = block.get("dimensions") or []
    units = ", ".join(f"{d['name']} [{d['unit']}]" for d in dims if d.get("unit"))
    heading = title or f"identification.select ({block.get('kind')}): tests"
    table = Table(title=heading + (f"; {units}" if units else ""), title_justify="left")
    table.add_column("#", justify="right", no_wrap=True)
    table.add_column("origin", no_wrap=True)
    items = [[f"{name}={format_value(value)}" for name, value in (t.get("parameters") or {}).items()] for t in tests]
    widest = max((len(i) for row in items for i in row), default=10)
    table.add_column("parameters", min_width=widest, overflow="fold")
    table.add_column("when run", justify="right", no_wrap=True)
    now = any(t.get("objective") is not None for t in tests)
    if now:
        table.add_column("now", justify="right", no_wrap=True)
    table.add_column("violated", no_wrap=True)
    table.add_column("added", no_wrap=True)
    for t, row in zip(tests, items):
        cells = [str(t.get("index")), str(t.get("origin")), "  ".join(row), format_value(t.get("objective_when_run"))]
        if now:
            cells.append(format_value(t.get("objective")))
        cells += [styled("yes", "red") if t.get("violated") else "no", "yes" if t.get("added") else "no"]
        table.add_row(*cells)
    table.caption = "objective: worst normalised excess of a test's torque over the set (> 0: falsified)"
    return Group(table, Text(stop_line(block)))


def stop_line(block: dict[str, Any]) -> str:
    """Why testing stopped (or that it goes on): the tests run, the GP's max and mean P(violation), the first violation.

    ``stop.reason`` is ``probability`` (max P(violation) below ``stop_probability``),
    ``budget``, or None (a real robot's tests that go on); without
    ``max_probability`` the Gaussian process is not fitted yet (fewer than
    ``initial`` tests).
    """
    stop = block.get("stop") or {}
    tests, budget, reason = stop.get("tests"), block.get("budget"), stop.get("reason")
    if "max_probability" not in stop:
        model = f"the Gaussian process is fitted once the {block.get('initial')} space-filling tests have run"
    else:
        where = ", ".join(f"{name} = {format_value(v)}" for name, v in (stop.get("argmax") or {}).items())
        model = (
            f"max P(violation) {format_value(stop['max_probability'])}{' at ' + where if where else ''} "
            f"(stop below {format_value(block.get('stop_probability'))}), mean P(violation) "
            f"{format_value(stop.get('mean_probability'))} over the space"
        )
    verdict = {
        "probability": f"stop: the stop rule holds after {tests} tests (budget {budget})",
        "budget": f"stop: the budget of {budget} tests is spent",
    }.get(reason, f"keep testing: {tests} of at most {budget} tests run")
    first = block.get("first_violation")
    if first is None and "first_violation" not in block:
        return f"{verdict}; {model}"
    return f"{verdict}; {model}; first violation " + (
        f"test #{first - 1}, the {_ordinal(first)} run" if first else "none"
    )


def _ordinal(k: int) -> str:
    """1st, 2nd, 3rd, 4th, …, 11th, 12th, 13th, 21st."""
    suffix = "th" if 10 <= k % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(k % 10, "th")
    return f"{k}{suffix}"
