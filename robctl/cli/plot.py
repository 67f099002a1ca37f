"""``robctl plot``: PNG plots of run files or of a campaign."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from ..errors import SpecError
from .common import err_console, handles_errors


@handles_errors
def plot(inputs: list[Path] = typer.Argument(..., help="run files (.h5), or a campaign directory / campaign.json",
                                             exists=True, readable=True),
         out: Optional[Path] = typer.Option(None, "--out", file_okay=False,
                                            help="output directory (default: next to the first input)"),
         allow_different: bool = typer.Option(
             False, "--allow-different", help="overlay runs even if their robot or trajectory differ")) -> None:
    """Plot runs (tracking error, torques, bound band) or a campaign (error distributions), as PNG.

    Run files plotted together must share robot and trajectory (unless --allow-different).
    """
    from ..plots import plot_campaign, plot_comparison

    campaign = [p for p in inputs if p.is_dir() or p.suffix == ".json"]
    if campaign:
        if len(inputs) != 1:
            raise SpecError("give run files or one campaign, not both", path="INPUTS")
        from ..campaign import flat_rows, read_campaign

        data = read_campaign(campaign[0])
        directory = campaign[0] if campaign[0].is_dir() else campaign[0].parent
        written = plot_campaign(flat_rows(data["runs"]), out or directory / "plots")
    else:
        first = inputs[0]
        written = plot_comparison(inputs, out or first.with_name(first.stem + "-plots"), allow_different)
    for path in written:
        err_console.print(f"wrote {path}")
