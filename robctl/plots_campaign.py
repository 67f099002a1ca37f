"""Campaign figures: distributions over plants (ECDFs or boxes) and the metric against the drawn parameters.

matplotlib is imported lazily (`robctl.plotstyle`); colours per group come
from `robctl.plotstyle.label_styles`, so a group is drawn alike in every
figure of a campaign report.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .metrics import Campaign, campaign_metrics
from .plotstyle import (
    DEFAULT_OPTIONS,
    MEDIAN_COLOR,
    PAPER_WIDTH_IN,
    FigureOptions,
    LineStyle,
    label_styles,
    new_figure,
    output_paths,
    save_figure,
    styled,
)
from .status import RunStatus

ECDF_BELOW = 20
"""Campaigns with fewer plants show empirical distribution functions instead of box plots (`campaign_figure`)."""

CAMPAIGN_METRICS = [(m.key, m.short_label, m.unit) for m in campaign_metrics(Campaign.PLOT)]
"""Panels of the campaign plot, (key, label, unit): the registry's `Campaign.PLOT` metrics."""


def plot_campaign(
    rows: Sequence[dict[str, Any]],
    out_dir: Path,
    metrics: Sequence[tuple[str, str, str]] = CAMPAIGN_METRICS,
    options: FigureOptions = DEFAULT_OPTIONS,
    exist: str = "suffix",
) -> list[Path]:
    """Error distributions over a campaign's runs (one box per controller and setting).

    Parameters
    ----------
    rows : sequence of dict
        The campaign's per-run table (``campaign.json`` ``runs``): each with
        ``group`` (controller and setting label), ``status`` and the metrics.
    out_dir : Path
        Created if needed.
    metrics : sequence of (key, label, unit)
        Panels, left to right.
    options : FigureOptions
        Format, dpi, size, style.
    exist : {"suffix", "refuse", "overwrite"}
        As `plot_comparison`.

    Returns
    -------
    list of Path
        ``[out_dir / "campaign_errors.<format>"]``.
    """
    (path,) = output_paths(Path(out_dir), ["campaign_errors"], options.format, exist)
    with styled(options):
        return [save_figure(campaign_figure(rows, metrics, options=options), path, options)]


def campaign_figure(
    rows: Sequence[dict[str, Any]],
    metrics: Sequence[tuple[str, str, str]],
    styles: Mapping[str, LineStyle] | None = None,
    options: FigureOptions = DEFAULT_OPTIONS,
    kind: str = "auto",
) -> Any:
    """Figure: per metric, the distribution over the completed runs of each group.

    ``kind="box"``: a horizontal box plot per group with the runs as dots;
    ``"ecdf"``: the empirical distribution function of each group (a step
    per run, the fraction of plants at or below a value); ``"auto"``: ECDFs
    below `ECDF_BELOW` plants (a box over 3 plants shows quartiles that are
    not there), boxes from there. Dots, steps and box outlines take the
    group's colour (`label_styles` over the groups in order), medians are
    neutral (`MEDIAN_COLOR`).
    """
    groups = list(dict.fromkeys(str(r["group"]) for r in rows))
    styles = styles or label_styles(groups)
    if kind == "auto":
        plants = (
            len({r.get("plant") for r in rows})
            if all("plant" in r for r in rows)
            else max((sum(str(r["group"]) == g for r in rows) for g in groups), default=0)
        )
        kind = "ecdf" if plants < ECDF_BELOW else "box"
    if kind == "ecdf":
        return _ecdf_figure(rows, metrics, groups, styles, options)
    with styled(options):
        width = options.size[0] if options.size else (PAPER_WIDTH_IN * 2 if options.paper else 2.9 * len(metrics) + 2.2)
        fig, axes = new_figure(
            1, height=0.9 + 0.45 * len(groups), ncols=len(metrics), width=width, sharey=True, options=options
        )
        rng = np.random.default_rng(0)  # jitter of the dots only
        positions = np.arange(len(groups), 0, -1)  # first group on top
        fonts = options.fonts
        for ax, (key, label, unit) in zip(axes, metrics):
            data = [
                np.array(
                    [
                        r[key]
                        for r in rows
                        if str(r["group"]) == g and r.get("status") == RunStatus.OK and r.get(key) is not None
                    ],
                    dtype=float,
                )
                for g in groups
            ]
            boxes = ax.boxplot(
                [d if d.size else [np.nan] for d in data],
                positions=positions,
                orientation="horizontal",
                showfliers=False,
                widths=0.5,
                patch_artist=False,
                medianprops={"color": MEDIAN_COLOR, "lw": 1.2, "gid": "median"},
            )
            for k, g in enumerate(groups):
                color = styles[g].color
                boxes["boxes"][k].set_color(color)
                for part in ("whiskers", "caps"):
                    for artist in boxes[part][2 * k : 2 * k + 2]:
                        artist.set_color(color)
            for y, d, g in zip(positions, data, groups):
                ax.plot(d, y + rng.uniform(-0.15, 0.15, d.size), ".", ms=4, alpha=0.7, color=styles[g].color)
            if _spans_decades(data):
                from matplotlib.ticker import NullFormatter

                ax.set_xscale("log")
                ax.xaxis.set_minor_formatter(NullFormatter())  # labelled minor ticks overlap on a short span
            ax.set_xlabel(f"{label} [{unit}]", fontsize=fonts["label"])
            if not options.paper:
                ax.set_title(f"{label} over plants", fontsize=fonts["title"])
            ax.grid(axis="x", alpha=0.3)
        axes[0].set_yticks(positions, [_group_tick(rows, g) for g in groups], fontsize=fonts["tick"])
        diverged = sum(r.get("status") == RunStatus.DIVERGED for r in rows)
        failed = sum(r.get("status") not in (RunStatus.OK, RunStatus.DIVERGED) for r in rows)
        if not options.paper:
            fig.suptitle(
                f"campaign: {len(rows)} runs, {diverged} diverged, {failed} failed (boxes and dots: completed runs)",
                fontsize=fonts["title"],
            )
    return fig


def _ecdf_figure(
    rows: Sequence[dict[str, Any]],
    metrics: Sequence[tuple[str, str, str]],
    groups: Sequence[str],
    styles: Mapping[str, LineStyle],
    options: FigureOptions,
) -> Any:
    """Figure: per metric, each group's empirical distribution function over its completed runs."""
    with styled(options):
        width = options.size[0] if options.size else (PAPER_WIDTH_IN * 2 if options.paper else 2.9 * len(metrics) + 2.2)
        fig, axes = new_figure(1, height=2.4, ncols=len(metrics), width=width, sharey=True, options=options)
        fonts = options.fonts
        for ax, (key, label, unit) in zip(axes, metrics):
            data = [
                np.sort(
                    np.array(
                        [
                            r[key]
                            for r in rows
                            if str(r["group"]) == g and r.get("status") == RunStatus.OK and r.get(key) is not None
                        ],
                        dtype=float,
                    )
                )
                for g in groups
            ]
            if not any(d.size for d in data):
                ax.text(
                    0.5,
                    0.5,
                    "no completed run\nhas this metric",
                    transform=ax.transAxes,
                    ha="center",
                    va="center",
                    fontsize=fonts["note"],
                    color="0.4",
                )
            for g, d in zip(groups, data):
                if not d.size:
                    continue
                y = np.arange(1, d.size + 1) / d.size
                ax.step(
                    np.concatenate([[d[0]], d]),
                    np.concatenate([[0.0], y]),
                    where="post",
                    color=styles[g].color,
                    ls=styles[g].linestyle,
                    lw=1.1,
                    label=f"{g} (n={d.size})",
                    gid="ecdf",
                )
                ax.plot(d, y, ".", color=styles[g].color, ms=4)
            if _spans_decades(data):
                from matplotlib.ticker import NullFormatter

                ax.set_xscale("log")
                ax.xaxis.set_minor_formatter(NullFormatter())
            ax.set_xlabel(f"{label} [{unit}]", fontsize=fonts["label"])
            if not options.paper:
                ax.set_title(f"{label} over plants", fontsize=fonts["title"])
            ax.grid(alpha=0.3)
            ax.set_ylim(0, 1.05)
        axes[0].set_ylabel("fraction of plants ≤ value", fontsize=fonts["label"])
        handles, labels = axes[0].get_legend_handles_labels()
        ticks = {g: _group_tick(rows, g) for g in groups}
        labels = [
            ticks.get(label.rsplit(" (n=", 1)[0], label) + " (n=" + label.rsplit(" (n=", 1)[1]
            if " (n=" in label
            else label
            for label in labels
        ]
        fig.legend(
            handles,
            labels,
            loc="outside lower center",
            ncols=min(4, len(labels)),
            fontsize=fonts["legend"],
            frameon=False,
        )
        diverged = sum(r.get("status") == RunStatus.DIVERGED for r in rows)
        failed = sum(r.get("status") not in (RunStatus.OK, RunStatus.DIVERGED) for r in rows)
        if not options.paper:
            fig.suptitle(
                f"campaign: {len(rows)} runs, {diverged} diverged, {failed} failed "
                "(empirical distribution of the completed runs)",
                fontsize=fonts["title"],
            )
    return fig


def parameter_scatter_figure(
    rows: Sequence[dict[str, Any]],
    plants: Sequence[dict[str, Any]],
    names: Sequence[str],
    key: str,
    limit: int = 8,
    options: FigureOptions = DEFAULT_OPTIONS,
) -> Any | None:
    """Figure: metric ``key`` of every completed run against each plant's drawn coordinate δ_k.

    Parameters
    ----------
    rows : sequence of dict
        The campaign's runs (``plant``, ``group``, ``status`` and the metrics).
    plants : sequence of dict
        ``campaign.json`` ``plants``: ``index`` and ``delta`` (k,).
    names : sequence of str
        Generator names, (k,).
    key : str
        The metric (scalar; a per-joint value by its largest joint).
    limit : int
        At most this many coordinates, those with the largest |Spearman
        rank correlation| with the metric (over all groups) first.

    Returns
    -------
    Figure or None
        None when no completed run has the metric.
    """
    from .comparison import scalar_score
    from .metrics import METRICS

    delta = {int(p["index"]): np.asarray(p.get("delta") or [], dtype=float) for p in plants if "index" in p}
    points = [
        (str(r["group"]), delta[int(r["plant"])], scalar_score(r.get(key)))
        for r in rows
        if r.get("status") == RunStatus.OK and r.get("plant") in delta
    ]
    points = [p for p in points if math.isfinite(p[2]) and p[1].size == len(names)]
    if not points:
        return None
    x = np.array([p[1] for p in points])
    y = np.array([p[2] for p in points])

    from scipy.stats import rankdata

    def correlation(k: int) -> float:
        """Spearman's ρ: the correlation of the ranks (ties share their mean rank); 0 for a constant."""
        a, b = rankdata(x[:, k]), rankdata(y)
        if np.ptp(a) == 0 or np.ptp(b) == 0:
            return 0.0
        return float(np.corrcoef(a, b)[0, 1])

    rho = [correlation(k) for k in range(len(names))]
    order = sorted(range(len(names)), key=lambda k: -abs(rho[k]))[:limit]
    groups = list(dict.fromkeys(p[0] for p in points))
    styles = label_styles(list(dict.fromkeys(str(r["group"]) for r in rows)))
    info = METRICS.get(key)
    ncols = min(4, len(order))
    nrows = int(math.ceil(len(order) / ncols))
    with styled(options):
        fig, axes = new_figure(nrows, height=2.0, ncols=ncols, width=2.6 * ncols + 1.6, sharey=True, options=options)
        for ax, k in zip(axes, order):
            for g in groups:
                chosen = [i for i, p in enumerate(points) if p[0] == g]
                ax.plot(x[chosen, k], y[chosen], "o", ms=3.5, alpha=0.8, color=styles[g].color, label=g)
            ax.set_xlabel(f"δ {names[k]} (ρ = {rho[k]:+.2f})", fontsize=options.fonts["label"])
            ax.set_xlim(-1.05, 1.05)
            ax.set_xticks([-1.0, -0.5, 0.0, 0.5, 1.0], ["−1", "", "0", "", "1"])
            ax.grid(alpha=0.3)
        for ax in axes[len(order) :]:
            ax.set_visible(False)
        for row in range(nrows):
            axes[row * ncols].set_ylabel(
                f"{info.label if info else key} [{info.unit if info else ''}]", fontsize=options.fonts["label"]
            )
        handles, labels = axes[0].get_legend_handles_labels()
        fig.legend(
            handles,
            labels,
            loc="outside lower center",
            ncols=min(4, len(labels)),
            fontsize=options.fonts["legend"],
            frameon=False,
        )
    return fig


def _spans_decades(data: Sequence[np.ndarray], ratio: float = 30.0) -> bool:
    """Whether positive values span more than ``ratio`` (then a log axis reads better)."""
    values = np.concatenate([d for d in data if d.size] or [np.zeros(0)])
    values = values[values > 0]
    return values.size > 1 and values.max() / values.min() > ratio and values.size == sum(d.size for d in data)


def _group_tick(rows: Sequence[dict[str, Any]], group: str) -> str:
    """Tick label of a group: its name, plus how many runs completed when not all did."""
    members = [r for r in rows if str(r["group"]) == group]
    ok = sum(r.get("status") == RunStatus.OK for r in members)
    return group if ok == len(members) else f"{group} — {ok}/{len(members)} completed"
