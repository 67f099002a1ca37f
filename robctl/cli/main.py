"""Thin main: one typer app, each command in its own module."""

from __future__ import annotations

import typer

from . import compare as compare_cmd
from . import identify as identify_cmd
from . import inspect as inspect_cmds
from . import plot as plot_cmd
from . import run as run_cmd

app = typer.Typer(
    name="robctl",
    help="Experiment runner for robust tracking control of robot manipulators.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
app.command("run")(run_cmd.run)
app.command("validate")(run_cmd.validate)
app.command("show")(inspect_cmds.show)
app.command("list")(inspect_cmds.list_available)
app.command("compare")(compare_cmd.compare)
app.command("plot")(plot_cmd.plot)
app.command("identify")(identify_cmd.identify)


def main() -> None:
    """Console-script entry point."""
    app()


if __name__ == "__main__":
    main()
