"""Shared CLI plumbing: consoles, error → exit-code mapping, JSON output.

Exit codes (an interface for scripts, README "What robctl guarantees"): 0
success; 1 the experiment ran but failed, diverged, was interrupted (SIGINT,
SIGTERM) or could not be written; 2 bad input.

Text is printed as it is: both consoles have Rich markup and emoji codes
off, so a message, a spec value, a file name, an exception or a plugin's
description prints verbatim (``[bold]``, ``:x:`` and ``[/]`` included).
Styling is explicit: `tagged` (``error:``, ``warning:``, …) and `styled`
build `rich.text.Text` whose user parts are never parsed. Control
characters are escaped (`robctl.text`): the consoles are `SafeConsole`, and
`styled`/`tagged` escape what they wrap, so an ``ESC`` from a label, a run
file or a path prints as ``\\x1b``.
"""

from __future__ import annotations

import functools
import json
import os
import sys
from collections.abc import Callable
from typing import Any, TypeVar

import typer
from rich.text import Text
from typer.core import TyperCommand, TyperGroup

from ..errors import FaultError, RobctlError, RunWriteError, SpecError
from ..limits import DEFAULT_MAX_MEMORY, DEFAULT_MAX_STEPS, RunLimits, parse_count, parse_size
from ..plain import to_plain
from ..text import SafeConsole, escape_control

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2

err_console = SafeConsole(stderr=True, highlight=False, soft_wrap=True, markup=False, emoji=False)
out_console = SafeConsole(highlight=False, markup=False, emoji=False)


def styled(text: object, style: str) -> Text:
    """``text`` (verbatim, never parsed as markup) in a Rich ``style``, e.g. ``styled(status, "green")``."""
    return Text(escape_control(text), style=style)


def tagged(tag: str, text: object = "", style: str = "bold red") -> Text:
    """``tag`` in ``style``, then ``text`` verbatim: ``tagged("error:", err)``, ``tagged("warning:", w, "yellow")``."""
    return Text.assemble((tag, style), (" " + escape_control(text)) if str(text) else "")


def print_warning(text: object) -> None:
    """``warning: text`` on stderr (``text`` verbatim)."""
    err_console.print(tagged("warning:", text, "yellow"))


def warn_shadowed_kinds(kinds: Any) -> None:
    """Warn about installed entry points named like the built-in ``kinds`` used (they are ignored)."""
    from ..controllers import REGISTRY
    from ..controllers.plugins import shadowing_warnings

    for line in shadowing_warnings([k for k in kinds if isinstance(k, str) and k in REGISTRY]):
        print_warning(line)


F = TypeVar("F", bound=Callable[..., Any])


def _flags_without_metavar(params: list[Any]) -> list[Any]:
    """Boolean flags (``--json``, ``--help``) shown as flags in help, not as ``--json <bool>``."""
    for param in params:
        if getattr(param, "is_flag", False) and param.metavar is None:
            param.metavar = ""
    return params


class FlagCommand(TyperCommand):
    """A typer command whose help shows boolean flags without a ``<bool>`` value."""

    def get_params(self, ctx: Any) -> list[Any]:
        return _flags_without_metavar(super().get_params(ctx))


class FlagGroup(TyperGroup):
    """The top-level group, with flags shown as for `FlagCommand`."""

    def get_params(self, ctx: Any) -> list[Any]:
        return _flags_without_metavar(super().get_params(ctx))


def handles_errors(func: F) -> F:
    """Turn robctl's errors into one screen on stderr and the right exit code, never a traceback."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except typer.Exit:
            raise
        except SpecError as err:
            print_spec_error(err)
            raise typer.Exit(EXIT_BAD_INPUT) from None
        except (RunWriteError, FaultError) as err:  # the experiment ran, its file could not be written, or a fault
            err_console.print(tagged("error:", err))
            raise typer.Exit(EXIT_FAILED) from None
        except (RobctlError, FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError) as err:
            err_console.print(tagged("error:", err))
            raise typer.Exit(EXIT_BAD_INPUT) from None
        except KeyboardInterrupt as err:  # a message, where the interrupted code says what it kept
            err_console.print(
                tagged("interrupted:", str(err), "yellow") if str(err) else styled("interrupted", "yellow")
            )
            raise typer.Exit(EXIT_FAILED) from None
        except Exception as err:  # a bug or a numerical failure: say so briefly
            if os.environ.get("ROBCTL_DEBUG"):
                raise
            err_console.print(tagged("failed:", f"{type(err).__name__}: {err}\n(set ROBCTL_DEBUG=1 for the traceback)"))
            raise typer.Exit(EXIT_FAILED) from None

    return wrapper  # type: ignore[return-value]


MAX_MEMORY_OPT = typer.Option(
    None,
    "--max-memory",
    metavar="SIZE",
    help=f"cap on one run's estimated memory, e.g. 8G (default {DEFAULT_MAX_MEMORY // 2**30}G)",
)
MAX_STEPS_OPT = typer.Option(
    None,
    "--max-steps",
    metavar="N",
    help=f"cap on one run's RK4 steps, samples × substeps (default {DEFAULT_MAX_STEPS:.0e})",
)


def run_limits(max_memory: str | None, max_steps: str | None) -> RunLimits:
    """The caps of ``--max-memory`` and ``--max-steps`` (defaults where not given)."""
    defaults = RunLimits()
    return RunLimits(
        parse_size(max_memory) if max_memory is not None else defaults.max_memory,
        parse_count(max_steps) if max_steps is not None else defaults.max_steps,
    )


def print_spec_error(err: SpecError, limit: int = 15) -> None:
    """Print a SpecError's lines (``file:line: key.path: message``) to stderr."""
    lines = err.errors
    for line in lines[:limit]:
        err_console.print(tagged("error:", line))
    if len(lines) > limit:
        err_console.print(f"... and {len(lines) - limit} more")


def print_json(data: Any) -> None:
    """Machine-readable output: JSON on stdout only."""
    sys.stdout.write(json.dumps(to_plain(data), indent=2, allow_nan=False) + "\n")
    sys.stdout.flush()
