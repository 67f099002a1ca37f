"""Thin main: one typer app, each command in its own module.

The command modules import only light modules at the top (typer, rich,
robctl's errors/metrics); numerics (pinocchio, scipy, h5py, matplotlib,
dask, highspy) are imported inside the commands, so ``--help`` is fast.
"""

from __future__ import annotations

import typer

from .. import __version__
from . import check as check_cmd
from . import compare as compare_cmd
from . import identify_active as identify_group
from . import inspect as inspect_cmds
from . import plot as plot_cmd
from . import report as report_cmd
from . import run as run_cmd
from .common import FlagCommand, FlagGroup

app = typer.Typer(
    name="robctl",
    help="Experiment runner for robust tracking control of robot manipulators.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    cls=FlagGroup,
)


def _print_version(value: bool) -> None:
    if value:
        typer.echo(f"robctl {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", is_eager=True, callback=_print_version, help="print the version and exit"
    ),
) -> None:
    """Experiment runner for robust tracking control of robot manipulators."""


for _name, _func in (
    ("run", run_cmd.run),
    ("validate", run_cmd.validate),
    ("show", inspect_cmds.show),
    ("list", inspect_cmds.list_available),
    ("compare", compare_cmd.compare),
    ("plot", plot_cmd.plot),
    ("report", report_cmd.report),
    ("check-controller", check_cmd.check_controller),
):
    app.command(_name, cls=FlagCommand)(_func)
app.add_typer(identify_group.app, name="identify")  # `robctl identify DATA...` is its default command, the fit


def main() -> None:
    """Console-script entry point."""
    app()


if __name__ == "__main__":
    main()
