"""``robctl report``: one self-contained HTML page of runs or of a campaign."""

from __future__ import annotations

from pathlib import Path

import typer

from ..errors import SpecError
from .common import err_console, handles_errors
from .plot import SIZE_OPT, STYLE_OPT, Format, Style, figure_options


@handles_errors
def report(
    inputs: list[Path] = typer.Argument(
        ...,
        help="run files (.h5); or a campaign directory / campaign.json; "
        "or an identified set (.yaml) then more data files",
        exists=True,
        readable=True,
    ),
    out: Path = typer.Option(Path("report.html"), "--out", dir_okay=False, help="the HTML file to write"),
    force: bool = typer.Option(False, "--force", help="overwrite --out if it exists"),
    allow_different: bool = typer.Option(
        False, "--allow-different", help="report runs even if their plant or trajectory differ"
    ),
    dpi: float | None = typer.Option(None, "--dpi", help="resolution of the embedded figures (default 110)"),
    size: str | None = SIZE_OPT,
    style: Style = STYLE_OPT,
) -> None:
    """Write one self-contained HTML page (no network access, figures embedded) of runs or a campaign.

    The page holds the resolved spec, the robot, plant, nominal and
    uncertainty set in words, the metrics table (best value per row
    marked), the guarantee checks and the plots; for a campaign, the
    distributions, the worst runs and every run with a link to its file;
    for an identified set (``robctl identify --out bounds.yaml``), its
    intervals, the containment on its training data and on the DATA files
    given after it, and the band plot of each.
    """
    from ..report import check_report_target, write_report
    from ..report_campaign import write_campaign_report

    check_report_target(out, "--out", force)
    options = (
        None
        if dpi is None and size is None and style is Style.screen
        else figure_options(Format.png, 110.0 if dpi is None else dpi, size, style)
    )
    if inputs[0].suffix.lower() in (".yaml", ".yml"):
        from ..report_identify import write_identification_report

        write_identification_report(inputs[0], inputs[1:], out)
        err_console.print(f"wrote {out}")
        return
    campaign = [p for p in inputs if p.is_dir() or p.suffix == ".json"]
    if campaign:
        if len(inputs) != 1:
            raise SpecError("give run files or one campaign, not both", path="INPUTS")
        write_campaign_report(campaign[0], out, options)
    else:
        write_report(inputs, out, allow_different=allow_different, options=options)
    err_console.print(f"wrote {out}")
