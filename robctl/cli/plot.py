"""``robctl plot``: figures (PNG, PDF or SVG) of run files or of a campaign."""

from __future__ import annotations

from enum import Enum
from pathlib import Path

import typer

from ..errors import SpecError
from .common import err_console, handles_errors


class Format(str, Enum):
    png = "png"
    pdf = "pdf"
    svg = "svg"


class Style(str, Enum):
    screen = "screen"
    paper = "paper"


FORMAT_OPT = typer.Option(Format.png, "--format", help="figure file format: png | pdf | svg (vector, text as text)")
DPI_OPT = typer.Option(None, "--dpi", help="dots per inch (default 90; of the rasterised dense traces in pdf/svg)")
SIZE_OPT = typer.Option(None, "--size", metavar="WxH", help="figure size in inches, e.g. 3.5x2.6")
STYLE_OPT = typer.Option(
    Style.screen,
    "--style",
    help="screen (9 in wide, titles, legend beside) or paper (serif, 3.5 in wide, small "
    "fonts, legend above, no titles)",
)
LOG_Y_OPT = typer.Option(False, "--log-y", help="draw ‖e‖ on a logarithmic axis")


def figure_options(
    fmt: Format = Format.png,
    dpi: float | None = None,
    size: str | None = None,
    style: Style = Style.screen,
    log_y: bool = False,
):  # -> robctl.plots.FigureOptions
    """The `robctl.plots.FigureOptions` of the figure options (bad values: `SpecError` naming the option)."""
    from ..plots import DPI, FigureOptions, parse_size

    return FigureOptions(
        format=Format(fmt).value,
        dpi=float(DPI if dpi is None else dpi),
        size=parse_size(size),
        paper=Style(style) is Style.paper,
        log_y=log_y,
    )


@handles_errors
def plot(
    inputs: list[Path] = typer.Argument(
        ..., help="run files (.h5), or a campaign directory / campaign.json", exists=True, readable=True
    ),
    out: Path | None = typer.Option(
        None, "--out", file_okay=False, help="output directory (default: next to the first input)"
    ),
    allow_different: bool = typer.Option(
        False, "--allow-different", help="overlay runs even if their robot or trajectory differ"
    ),
    force: bool = typer.Option(False, "--force", help="overwrite figures that exist in --out"),
    fmt: Format = FORMAT_OPT,
    dpi: float | None = DPI_OPT,
    size: str | None = SIZE_OPT,
    style: Style = STYLE_OPT,
    log_y: bool = LOG_Y_OPT,
) -> None:
    """Plot runs (tracking error, joints, torques, ultimate bound, bound band) or a campaign (distributions).

    Run files plotted together must share robot and trajectory (unless
    --allow-different). An existing figure is never replaced without
    --force (exit 2, nothing written). ``--style paper --format pdf`` gives
    figures for a two-column paper.
    """
    from ..plots import plot_campaign, plot_comparison

    options = figure_options(fmt, dpi, size, style, log_y)
    exist = "overwrite" if force else "refuse"
    campaign = [p for p in inputs if p.is_dir() or p.suffix == ".json"]
    if campaign:
        if len(inputs) != 1:
            raise SpecError("give run files or one campaign, not both", path="INPUTS")
        from ..campaign import flat_rows, read_campaign

        data = read_campaign(campaign[0])
        directory = campaign[0] if campaign[0].is_dir() else campaign[0].parent
        written = plot_campaign(flat_rows(data["runs"]), out or directory / "plots", options=options, exist=exist)
    else:
        first = inputs[0]
        written = plot_comparison(
            inputs, out or first.with_name(first.stem + "-plots"), allow_different, options=options, exist=exist
        )
    for path in written:
        err_console.print(f"wrote {path}")
