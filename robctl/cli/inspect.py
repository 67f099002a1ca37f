"""``robctl show`` and ``robctl list``."""

from __future__ import annotations

import json
from enum import Enum
from pathlib import Path

import typer
from rich.table import Table

from .common import EXIT_FAILED, err_console, handles_errors, out_console, print_json, print_warning, styled
from .render import summary_table, terminal_width


class What(str, Enum):
    controllers = "controllers"
    robots = "robots"
    trajectories = "trajectories"
    metrics = "metrics"


SINGULAR = {
    What.controllers: "controller",
    What.robots: "robot",
    What.trajectories: "trajectory",
    What.metrics: "metric",
}
"""Column header of each listing."""


@handles_errors
def show(
    run_files: list[Path] = typer.Argument(..., help="run files (.h5), one or more", exists=True, dir_okay=False),
    json_: bool = typer.Option(
        False, "--json", help='print the summary as JSON on stdout (several files: {"runs": [...]})'
    ),
) -> None:
    """Print the summaries of finished (or interrupted) runs, side by side, with a diverged run's reason.

    A live ``.partial`` (a run still writing it) is refused with exit 2; one
    left by a killed run has no summary (exit 1, the other files still shown).
    Text from the files (spec name, labels, attributes, reasons) is printed
    with control characters escaped (``\x1b``): the consoles are
    `robctl.text.SafeConsole`.
    """
    from ..runlog import read_run

    loaded = [(path, read_run(path)) for path in run_files]
    documents, failed = [], False
    for path, data in loaded:
        if "summary" not in data.groups:
            status = "running" if data.abandoned else data.attrs.get("status", "?")
            why = " — left by a run that was killed before it could finish the file" if data.abandoned else ""
            err_console.print(
                styled(f"{path}: no summary (status {status}, complete={data.attrs.get('complete')}){why}", "yellow")
            )
            documents.append({"file": str(path), "attrs": _public_attrs(data.attrs), "summary": {}})
            failed = True
            continue
        documents.append(
            {
                "file": str(path),
                "controller": data.attrs.get("controller"),
                "status": data.attrs.get("status"),
                "reason": data.attrs.get("reason", ""),
                "summary": data.summary,
            }
        )
    if json_:
        print_json(documents[0] if len(documents) == 1 else {"runs": documents})
    shown = [(path, data) for path, data in loaded if "summary" in data.groups]
    if shown and not json_:
        first_path, first = shown[0]
        title = (
            f"{first.attrs.get('spec_name', first_path.stem)}  ({first_path.name})"
            if len(shown) == 1
            else f"{first.attrs.get('spec_name', first_path.stem)}  ({len(shown)} runs)"
        )
        units = [json.loads(d.groups.get("controller", {}).get("constant_units_json", "{}")) for _, d in shown]
        names = _distinct([str(d.attrs.get("controller", "run")) for _, d in shown], [p.stem for p, _ in shown])
        joints = first.attrs.get("joint_names")
        out_console.print(
            summary_table(
                [d.summary for _, d in shown],
                names,
                title=title,
                units=units,
                joint_names=list(joints) if isinstance(joints, list) else (),
                reasons=[str(d.attrs.get("reason", "") or "") for _, d in shown],
            ),
            width=terminal_width(out_console),
        )
    if failed:
        raise typer.Exit(EXIT_FAILED)


def _distinct(names: list[str], stems: list[str]) -> list[str]:
    """Column headers: the controller names, with the file stem where a name repeats."""
    return [f"{n} ({s})" if names.count(n) > 1 else n for n, s in zip(names, stems)]


def _public_attrs(attrs: dict) -> dict:
    return {k: v for k, v in attrs.items() if k != "spec_yaml"}


@handles_errors
def list_available(
    what: What = typer.Argument(..., help="controllers | robots | trajectories | metrics"),
    json_: bool = typer.Option(False, "--json", help="print the list as JSON on stdout"),
) -> None:
    """List the available controllers, robots, trajectory kinds, or the metrics of run summaries.

    Controllers cite their paper as "seed 00N"; docs/papers.md in the repository is the key. Metrics are the
    registry's (key, label, unit, which way is better): the names ``compare --metric`` takes.
    """
    if what is What.metrics:
        _list_metrics(json_)
        return
    if what is What.controllers:
        from ..controllers import REGISTRY
        from ..controllers import available_controllers as items
        from ..controllers.plugins import shadowing_warnings

        for line in shadowing_warnings(REGISTRY):
            print_warning(line)
    elif what is What.robots:
        from ..robots import available_robots as items
    else:
        from ..trajectories import available_trajectories as items
    listed = items()
    if json_:
        print_json({what.value: [{"name": name, "description": desc} for name, desc in listed.items()]})
        return
    table = Table(show_header=True)
    table.add_column(SINGULAR[what], overflow="fold")
    table.add_column("description")
    for name, desc in listed.items():
        table.add_row(name, desc)
    if what is What.robots:
        _add_collection_rows(table)
    out_console.print(table)


def _add_collection_rows(table: Table) -> None:
    """The arms of Pinocchio's collection (example-robot-data), or how to install it."""
    from ..robot_collection import COLLECTION_INSTALL, collection_dir, collection_robots, collection_version

    if collection_dir() is None:
        table.add_row(
            "example-robot-data:NAME",
            f"Pinocchio's robot collection (panda, kinova, xarm7, ur3, ur10, z1, so101, ...): "
            f"not installed; {COLLECTION_INSTALL}",
        )
        return
    version = collection_version() or "?"
    for name, desc in collection_robots().items():
        table.add_row(name, f"{desc} (example-robot-data {version})")


def _list_metrics(json_: bool) -> None:
    """The metric registry `robctl.metrics.METRICS`: its compared rows (``--metric`` names) and summary rows."""
    from ..metrics import METRICS, Shown

    entries = [m for m in METRICS.values() if m.shown is not Shown.HIDDEN]
    if json_:
        print_json(
            {
                "metrics": [
                    {
                        "key": m.key,
                        "label": m.label,
                        "unit": m.unit or (f"(from {m.unit_key})" if m.unit_key else ""),
                        "better": m.better.value,
                        "compared": m.shown is Shown.ROW,
                        "campaign": m.campaign.value,
                    }
                    for m in entries
                ]
            }
        )
        return
    table = Table(show_header=True, title="metrics (compare --metric KEY)", title_justify="left")
    table.add_column("key", no_wrap=True)
    table.add_column("label")
    table.add_column("unit", no_wrap=True)
    table.add_column("better", no_wrap=True)
    for m in entries:
        unit = m.unit or ("per run" if m.unit_key else "")
        better = m.better.value if m.shown is Shown.ROW else f"{m.better.value} (summary only)"
        table.add_row(m.key, m.label, unit, better)
    out_console.print(table, width=terminal_width(out_console))
