"""``robctl check-controller``: run the controller contract (`robctl.contract`) on one controller."""

from __future__ import annotations

import typer
from rich.table import Table

from ..errors import SpecError
from .common import EXIT_FAILED, EXIT_OK, handles_errors, out_console, print_json, styled, warn_shadowed_kinds


@handles_errors
def check_controller(
    target: str = typer.Argument(..., help="package.module:ClassName, an entry-point name or a built-in kind"),
    robot: str | None = typer.Option(
        None, "--robot", help="robot name or URDF (default: planar2, rled1 for voltage controllers)"
    ),
    json_: bool = typer.Option(False, "--json", help="print the results as JSON on stdout"),
) -> None:
    """Check a controller against the interface: reset, shapes, finite outputs, allocation, no true plant.

    Exit 0 if every check passes, 1 if one fails (a class that cannot be
    built, e.g. an abstract one, fails ``instantiable``), 2 if the
    controller does not load.
    """
    from ..contract import run_contract
    from ..controllers import REGISTRY
    from ..controllers.plugins import ENTRY_POINT_GROUP, load_plugin_class, plugin_target, unknown_kind_message

    if target not in REGISTRY and plugin_target(target) is None:
        raise SpecError(
            unknown_kind_message(target, list(REGISTRY)) + f"; a controller is a built-in kind, an "
            f"'{ENTRY_POINT_GROUP}' entry point or 'package.module:ClassName'",
            path="TARGET",
        )
    try:
        cls = REGISTRY[target] if target in REGISTRY else load_plugin_class(target)
    except SpecError as err:
        raise SpecError(err.message, path="TARGET") from None
    warn_shadowed_kinds([target])
    results = run_contract(cls, robot)
    if json_:
        print_json({"controller": target, "checks": [r.__dict__ for r in results]})
    else:
        table = Table(title=f"contract of {target}", title_justify="left")
        for column in ("check", "result", "why"):
            table.add_column(column)
        for r in results:
            result = (
                styled("pass", "green")
                if r.passed
                else styled("skip", "yellow")
                if r.skipped
                else styled("FAIL", "bold red")
            )
            table.add_row(r.name, result, r.message)
        out_console.print(table)
    raise typer.Exit(EXIT_OK if all(r.passed for r in results) else EXIT_FAILED)
