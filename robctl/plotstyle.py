"""How robctl's figures look and are saved: options, the colour per label, layout helpers (matplotlib lazily).

`FigureOptions` (format png/pdf/svg, dpi, size, the ``paper`` style),
`label_styles` (one Okabe–Ito colour and line style per label, shared by
every figure of a report or campaign), `new_figure` (a constrained-layout
figure on its own Agg canvas), `fit_ylabel` (a y label that never outgrows
its panel), `label_joint_axes`, `output_paths` (never overwrite silently)
and `save_figure`. `robctl.plots` (runs, their traces drawn by
`robctl.plots_traces`) and `robctl.plots_campaign` (campaigns) draw with them.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .atomic import atomic_save
from .errors import SpecError
from .runlog import RunData
from .units import joint_unit

DPI = 90

FORMATS = ("png", "pdf", "svg")
"""Figure file formats (`FigureOptions.format`)."""

PAPER_WIDTH_IN = 3.5
"""Width of a ``paper`` figure, in: one column of a two-column paper."""

RASTER_POINTS = 2000
"""A line or band with more samples than this is rasterised inside vector files."""

PALETTE = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000")
"""Okabe & Ito's colour-blind-safe colours (blue, vermillion, bluish green, reddish purple, orange, sky blue,
black; yellow left out: it does not show on white), one per label in order."""

LINESTYLES = ("-", "--", "-.", ":")
"""Line style per round through `PALETTE` (labels 1–7 solid, 8–14 dashed…)."""

ENVELOPE_NOTE = "band: min–max of a chattering trace"
"""Legend entry explaining the envelopes (`robctl.plots_traces.draw_traces`), added once to a figure that has one."""

MEDIAN_COLOR = "0.15"
"""Box-plot medians: neutral, never a label's colour."""


@dataclass(frozen=True)
class FigureOptions:
    """How figures are drawn and saved.

    Attributes
    ----------
    format : str
        ``png``, ``pdf`` or ``svg`` (`FORMATS`).
    dpi : float
        Resolution, dots per inch (of the raster parts inside a vector file).
    size : (float, float) or None
        Width and height, in; None: 9 in wide (3.5 in for ``paper``), height by the number of panels.
    paper : bool
        Serif fonts, `PAPER_WIDTH_IN` wide, small fonts, legend above, no titles.
    log_y : bool
        A logarithmic ‖e‖ axis.
    """

    format: str = "png"
    dpi: float = DPI
    size: tuple[float, float] | None = None
    paper: bool = False
    log_y: bool = False

    def __post_init__(self) -> None:
        if self.format not in FORMATS:
            raise SpecError(f"unknown figure format '{self.format}' (one of {', '.join(FORMATS)})", path="--format")
        if not (math.isfinite(self.dpi) and self.dpi > 0):
            raise SpecError(f"--dpi must be a positive number, not {self.dpi}", path="--dpi")
        if self.size is not None and not all(math.isfinite(v) and v > 0 for v in self.size):
            raise SpecError(f"--size must be two positive numbers of inches, not {self.size}", path="--size")

    @property
    def fonts(self) -> dict[str, float]:
        """Font sizes, pt: ``tick``, ``label``, ``title``, ``legend``, ``note``."""
        if self.paper:
            return {"tick": 6.0, "label": 7.0, "title": 7.0, "legend": 6.0, "note": 6.0}
        return {"tick": 7.0, "label": 8.0, "title": 9.0, "legend": 7.0, "note": 7.0}

    def rc(self) -> dict[str, Any]:
        """matplotlib rc settings of the style (text as text in vector files always)."""
        rc: dict[str, Any] = {"pdf.fonttype": 42, "ps.fonttype": 42, "svg.fonttype": "none"}
        if self.paper:
            rc.update(
                {
                    "font.family": "serif",
                    "font.serif": ["STIXGeneral", "DejaVu Serif"],
                    "mathtext.fontset": "stix",
                    "axes.linewidth": 0.6,
                    "lines.linewidth": 0.9,
                }
            )
        return rc


DEFAULT_OPTIONS = FigureOptions()


def parse_size(text: str | None) -> tuple[float, float] | None:
    """``"WxH"`` (inches, ``3.5x2.6``) as (W, H); None passes. Raises `SpecError` (``--size``) otherwise."""
    if text is None:
        return None
    parts = text.lower().replace("×", "x").split("x")
    try:
        w, h = (float(p) for p in parts)
    except ValueError:
        raise SpecError(f"--size must be WIDTHxHEIGHT in inches (e.g. 3.5x2.6), not '{text}'", path="--size") from None
    if not (math.isfinite(w) and math.isfinite(h) and w > 0 and h > 0):
        raise SpecError(f"--size must be two positive numbers of inches, not '{text}'", path="--size")
    return w, h


@dataclass(frozen=True)
class LineStyle:
    """The colour (hex) and line style of one label in every figure."""

    color: str
    linestyle: str


def label_styles(labels: Sequence[str]) -> dict[str, LineStyle]:
    """One fixed `LineStyle` per distinct label, in order of first appearance.

    Label k (from 0) gets colour ``PALETTE[k % 7]`` and line style
    ``LINESTYLES[k // 7 % 4]``; build it once for all the figures of a
    report or campaign and pass it to each, so a label is drawn alike
    everywhere.
    """
    styles: dict[str, LineStyle] = {}
    for label in labels:
        if label not in styles:
            k = len(styles)
            styles[label] = LineStyle(PALETTE[k % len(PALETTE)], LINESTYLES[k // len(PALETTE) % len(LINESTYLES)])
    return styles


@contextlib.contextmanager
def styled(options: FigureOptions = DEFAULT_OPTIONS) -> Iterator[None]:
    """The options' matplotlib rc settings while a figure is built or saved."""
    import matplotlib

    with matplotlib.rc_context(options.rc()):
        yield


def output_paths(out_dir: Path, stems: Sequence[str], fmt: str = "png", exist: str = "suffix") -> list[Path]:
    """``out_dir/<stem>.<fmt>`` for every stem; ``out_dir`` is created.

    ``exist`` says what happens when a name is taken: ``"suffix"`` gives
    all with one suffix ``-1``, ``-2``… (the plots of one call share it),
    ``"refuse"`` raises `SpecError` naming the file (``--force`` to
    overwrite), ``"overwrite"`` keeps the names.
    """
    if exist not in ("suffix", "refuse", "overwrite"):
        raise ValueError(f"exist must be suffix, refuse or overwrite, not {exist!r}")
    out_dir.mkdir(parents=True, exist_ok=True)
    if exist != "suffix":
        paths = [out_dir / f"{stem}.{fmt}" for stem in stems]
        taken = [p for p in paths if p.exists()]
        if taken and exist == "refuse":
            raise SpecError(
                f"{taken[0]} exists"
                + (f" (and {len(taken) - 1} more)" if len(taken) > 1 else "")
                + "; pass --force to overwrite, or --out another directory",
                path="--out",
            )
        return paths
    i = 0
    while True:
        suffix = f"-{i}" if i else ""
        paths = [out_dir / f"{stem}{suffix}.{fmt}" for stem in stems]
        if not any(p.exists() for p in paths):
            return paths
        i += 1


def unique_pngs(out_dir: Path, stems: Sequence[str]) -> list[Path]:
    """``out_dir/<stem>.png`` for every stem, or all with one suffix ``-1``, ``-2``… if any is taken."""
    return output_paths(out_dir, stems, "png", "suffix")


def save_figure(fig: Any, path: Path, options: FigureOptions = DEFAULT_OPTIONS) -> Path:
    """Save ``fig`` to ``path`` in the options' format and dpi (no timestamp metadata), atomically; returns ``path``."""
    metadata: dict[str, Any] = (
        {"Software": None}
        if options.format == "png"
        else {"Creator": None, "Producer": None, "CreationDate": None}
        if options.format == "pdf"
        else {"Date": None}
    )
    with styled(options):
        return atomic_save(
            path, lambda tmp: fig.savefig(tmp, format=options.format, dpi=options.dpi, metadata=metadata), "plot"
        )


def new_figure(
    nrows: int,
    height: float,
    ncols: int = 1,
    width: float = 9.0,
    sharey: bool = False,
    options: FigureOptions = DEFAULT_OPTIONS,
) -> tuple[Any, list[Any]]:
    """A constrained-layout figure on its own Agg canvas, sized by ``options`` (size, paper) or the defaults."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if options.size is not None:
        size = options.size
    elif options.paper:
        size = (min(width, PAPER_WIDTH_IN) if ncols == 1 else width, 0.7 + 0.7 * height * nrows)
    else:
        size = (width, 0.8 + height * nrows)
    fig = Figure(figsize=size, dpi=options.dpi, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, sharex=ncols == 1, sharey=sharey, squeeze=False).ravel().tolist()
    for ax in axes:
        ax.tick_params(labelsize=options.fonts["tick"])
    return fig, axes


def fit_ylabel(ax: Any, text: str, fontsize: float, min_fontsize: float = 4.5) -> None:
    """Set the y label, broken into two lines and then shrunk until it is no taller than the axes.

    A y label taller than its panel runs into the neighbours and out of the
    figure (UR5's ``shoulder_pan_joint`` on a 1.5 in panel). The length is
    measured from the text's glyph outlines (no renderer needed).
    """
    from matplotlib.textpath import TextPath

    fig = ax.figure
    available = 0.92 * ax.get_position().height * fig.get_figheight() * 72.0  # pt
    lines = [text]
    if " [" in text:
        head, unit = text.rsplit(" [", 1)
        candidates = [[text], [head, "[" + unit]]
    else:
        candidates = [[text]]

    def length(line: str, size: float) -> float:
        return float(TextPath((0, 0), line, size=size).get_extents().width)

    size = fontsize
    for lines in candidates:
        if max(length(line, size) for line in lines) <= available:
            break
    while max(length(line, size) for line in lines) > available and size > min_fontsize:
        size -= 0.5
    ax.set_ylabel("\n".join(lines), fontsize=size)


def label_joint_axes(
    axes: Sequence[Any],
    run: RunData,
    n: int,
    symbol: str,
    unit: str,
    title: str,
    framealpha: float | None = None,
    options: FigureOptions = DEFAULT_OPTIONS,
) -> None:
    """Y labels "<symbol> <joint> [<unit>]" on the last n axes; title and legend on the first; time below.

    ``unit`` is a revolute joint's (rad, N·m): a prismatic joint's axis is
    labelled in its own unit (m, N: `robctl.units.joint_unit`).

    The legend sits beside the first axes (outside them), so it never covers
    data; in the paper style it sits above them, and there is no title.
    ``framealpha`` is the legend's (None: matplotlib's default).
    """
    fonts = options.fonts
    if n:
        types = run.joint_types
        for j, (ax, joint) in enumerate(zip(axes[-n:], joint_names(run, n))):
            fit_ylabel(
                ax, f"{symbol} {joint} [{joint_unit(unit, types[j]) if j < len(types) else unit}]", fonts["label"]
            )
    handles, labels = axes[0].get_legend_handles_labels()
    if any(c.get_gid() == "envelope" for ax in axes for c in ax.collections):
        from matplotlib.patches import Patch

        handles.append(Patch(color="0.6", alpha=0.4, lw=0))
        labels.append(ENVELOPE_NOTE)
    if options.paper:
        if labels:
            axes[0].legend(
                handles,
                labels,
                fontsize=fonts["legend"],
                loc="lower left",
                bbox_to_anchor=(0.0, 1.02),
                borderaxespad=0.0,
                ncols=min(3, len(labels)),
                frameon=False,
                handlelength=1.8,
                columnspacing=1.0,
            )
    else:
        axes[0].set_title(figure_title(run, title), fontsize=fonts["title"])
        axes[0].legend(
            handles,
            labels,
            fontsize=fonts["legend"],
            loc="upper left",
            bbox_to_anchor=(1.01, 1.0),
            borderaxespad=0.0,
            framealpha=framealpha,
        )  # beside the axes, never over the data
    axes[-1].set_xlabel("time [s]", fontsize=fonts["label"])


def dense(t: Sequence[float]) -> bool:
    """Whether a trace of these samples is rasterised inside vector files (over `RASTER_POINTS`)."""
    return len(t) > RASTER_POINTS


def joint_names(run: RunData, n: int) -> list[str]:
    """The run's ``n`` joint names (``q1``, ``q2``… when the file has none or another count)."""
    names = run.attrs.get("joint_names")
    return list(names) if isinstance(names, list) and len(names) == n else [f"q{j + 1}" for j in range(n)]


def figure_title(run: RunData, what: str) -> str:
    """``<spec> on <robot>: <what>``."""
    return f"{run.attrs.get('spec_name', '')} on {run.attrs.get('robot', '?')}: {what}"
