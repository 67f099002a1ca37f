"""``robctl compare``: run files (or one spec's controllers) side by side."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import typer
from rich.console import Group
from rich.table import Table
from rich.text import Text

from ..errors import SpecError
from ..paths import check_output_dir
from ..status import RunStatus, status_color
from .common import (
    EXIT_FAILED,
    EXIT_OK,
    MAX_MEMORY_OPT,
    MAX_STEPS_OPT,
    err_console,
    handles_errors,
    out_console,
    print_json,
    print_warning,
    run_limits,
    styled,
)
from .render import paged_tables, terminal_width, value_rows

if TYPE_CHECKING:
    from ..comparison import Comparison


@handles_errors
def compare(
    inputs: list[Path] = typer.Argument(
        ..., help="two or more run files (.h5), or one spec (.yaml)", exists=True, dir_okay=False, readable=True
    ),
    controller: list[str] | None = typer.Option(
        None,
        "--controller",
        help="with a spec: run this controller kind (the spec's entry of that kind "
        "if it has one, else default parameters); repeatable",
    ),
    metric: list[str] | None = typer.Option(None, "--metric", help="show only this metric; repeatable"),
    plot: Path | None = typer.Option(
        None, "--plot", file_okay=False, help="write comparison plots (PNG) to this directory"
    ),
    report: Path | None = typer.Option(
        None, "--report", dir_okay=False, help="write a self-contained HTML report of the comparison"
    ),
    json_: bool = typer.Option(False, "--json", help="print the comparison as JSON on stdout"),
    allow_different: bool = typer.Option(
        False, "--allow-different", help="compare runs even if their plant or trajectory differ"
    ),
    set_: list[str] | None = typer.Option(None, "--set", help="with a spec: override KEY.PATH=VALUE"),
    out: Path = typer.Option(
        Path("runs"), "--out", file_okay=False, help="with a spec: output directory for run files"
    ),
    max_memory: str | None = MAX_MEMORY_OPT,
    max_steps: str | None = MAX_STEPS_OPT,
) -> None:
    """Compare runs side by side (best value per metric highlighted).

    With run files, they must share plant and trajectory (unless --allow-different).
    With a spec, each controller runs on the identical plant, trajectory,
    disturbance and noise realisation, then the runs are compared.
    Every option is checked before anything runs.
    """
    from ..comparison import SPEC_SUFFIXES, check_metric_names, compare_runs, compare_spec, with_controllers
    from ..report import check_report_target

    check_metric_names(metric)
    if report is not None:
        check_report_target(report, "--report")
    specs = [p for p in inputs if p.suffix.lower() in SPEC_SUFFIXES]
    if specs:
        if len(inputs) != 1:
            raise SpecError("give either run files or a single spec, not both", path="INPUTS")
        from ..spec import load_spec

        loaded = load_spec(specs[0], set_ or [], run_limits(max_memory, max_steps))
        if controller:  # checked (unknown kinds refused) before the output directory is made
            loaded = with_controllers(loaded, controller)
        check_output_dir(out)
        comparison, runs = compare_spec(loaded, out, (), metric)
        for r in runs:
            err_console.print(f"wrote {r.path} ({r.attrs.get('status')})")
    else:
        if controller or set_:
            raise SpecError("--controller and --set need a spec, not run files", path="--controller")
        comparison, runs = compare_runs(inputs, metric, allow_different)
    for warning in comparison.warnings:
        print_warning(warning)
    if plot is not None:
        from ..plots import plot_comparison

        for path in plot_comparison([r.path for r in runs], plot, allow_different=True):  # checked above
            err_console.print(f"wrote {path}")
    if report is not None:
        from ..report import write_report

        write_report([r.path for r in runs], report, comparison=comparison)
        err_console.print(f"wrote {report}")
    if json_:
        print_json(comparison.to_dict())
    else:
        out_console.print(comparison_table(comparison), width=terminal_width(out_console))
    raise typer.Exit(EXIT_OK if all(s == RunStatus.OK for s in comparison.statuses) else EXIT_FAILED)


def best_marking() -> tuple[str, str]:
    """How the best value is marked: (suffix, legend) — bold green, plus ``*`` when stdout has no colour."""
    if not out_console.is_terminal or out_console.no_color:
        return "*", "best: *"
    return "", "best in bold green"


def best_cell(text: str, is_best: bool, mark: str) -> str | Text:
    """A table cell, styled as the best of its row if ``is_best``."""
    return styled(f"{text}{mark}", "bold green") if is_best else text


def comparison_tables(comparison: Comparison, width: int | None = None, joint_names: Sequence[str] = ()) -> list[Table]:
    """Rich tables: one row per metric (per-joint values as sub-rows per joint), one column per run, paged to
    the terminal width (`robctl.cli.render.paged_tables`); every run tied for best in bold green (``*``
    without colour)."""
    mark, legend = best_marking()
    key_rows: list[list[object]] = [["status", ""]]
    rows: list[list[object]] = [[styled(s, status_color(s)) for s in comparison.statuses]]
    for row in comparison.rows:
        best = set(row.best_all)

        def cell(i: int, text: str, component: int | None, best: set[int] = best) -> object:
            return best_cell(text, i in best, mark)

        for keys, values in value_rows(row.label, row.unit, row.values, joint_names, cell):
            key_rows.append(keys)
            rows.append(values)
    return paged_tables(
        f"comparison ({legend}, per row)",
        ["metric", "unit"],
        key_rows,
        comparison.names,
        rows,
        width or terminal_width(out_console),
        key_styles=[None, "dim"],
    )


def comparison_table(comparison: Comparison) -> Group:
    """`comparison_tables` at the terminal's width, then the rule of "best"."""
    from ..comparison import BEST_RULE

    return Group(*comparison_tables(comparison), Text(f"{BEST_RULE}.", style="dim"))
