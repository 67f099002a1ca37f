"""``robctl show`` and ``robctl list``."""

from __future__ import annotations

import json
from enum import Enum
from pathlib import Path

import typer
from rich.table import Table

from .common import EXIT_FAILED, err_console, handles_errors, out_console, print_json, print_warning, styled
from .render import summary_table


class What(str, Enum):
    controllers = "controllers"
    robots = "robots"
    trajectories = "trajectories"


SINGULAR = {What.controllers: "controller", What.robots: "robot", What.trajectories: "trajectory"}
"""Column header of each listing."""


@handles_errors
def show(run_file: Path = typer.Argument(..., help="run file (.h5)", exists=True, dir_okay=False),
         json_: bool = typer.Option(False, "--json", help="print the summary as JSON on stdout")) -> None:
    """Print the summary of a finished (or interrupted) run.

    A live ``.partial`` (a run still writing it) is refused with exit 2; one
    left by a killed run has no summary (exit 1).
    """
    from ..runlog import read_run

    data = read_run(run_file)
    if "summary" not in data.groups:
        status = data.attrs.get("status", "?")
        why = (" — left by a run that was killed before it could finish the file" if status == "running" else "")
        err_console.print(styled(f"{run_file}: no summary (status {status}, "
                                 f"complete={data.attrs.get('complete')}){why}", "yellow"))
        if json_:
            print_json({"file": str(run_file), "attrs": _public_attrs(data.attrs), "summary": {}})
        raise typer.Exit(EXIT_FAILED)
    if json_:
        print_json({"file": str(run_file), "controller": data.attrs.get("controller"),
                    "status": data.attrs.get("status"), "summary": data.summary})
        return
    title = f"{data.attrs.get('spec_name', run_file.stem)}  ({run_file.name})"
    units = json.loads(data.groups.get("controller", {}).get("constant_units_json", "{}"))
    out_console.print(summary_table([data.summary], [str(data.attrs.get("controller", "run"))], title=title,
                                    units=[units]))


def _public_attrs(attrs: dict) -> dict:
    return {k: v for k, v in attrs.items() if k != "spec_yaml"}


@handles_errors
def list_available(what: What = typer.Argument(..., help="controllers | robots | trajectories")) -> None:
    """List the available controllers, robots or trajectory kinds.

    Controllers cite their paper as "seed 00N"; docs/papers.md in the repository is the key.
    """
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
    table = Table(show_header=True)
    table.add_column(SINGULAR[what])
    table.add_column("description")
    for name, desc in items().items():
        table.add_row(name, desc)
    out_console.print(table)
