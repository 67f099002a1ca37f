"""The page of a campaign (``robctl report CAMPAIGN_DIR``): the run page's parts and the campaign's own.

The campaign in words, the Setup, constants and resolved spec of each
group's first completed run (`robctl.report`'s sections), the aggregate
statistics with n and bootstrap intervals, the distributions over plants
(ECDFs below 20 plants), each plant's drawn coordinates with the metric
against them, the worst runs and every run with a relative link to its
file. Groups (controller and setting) are shown per controller, each one's
sweep settings together (`grouped_by_controller`); ``--style``, ``--size``
and ``--dpi`` reach every figure. The page fetches nothing.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import __version__
from .atomic import atomic_write_text
from .campaign.store import read_campaign
from .comparison import best_index, scalar_score
from .metrics import METRICS, format_value
from .report import REPORT_DPI, constants_section, relative_link, setup_section, shorten, spec_section, tied_best
from .report_html import Cell, definition_list, esc, figure, page, table
from .runlog import RunData
from .status import PENDING, RunStatus

if TYPE_CHECKING:
    from .plots import FigureOptions

WORST_RUNS = 5
"""Rows of the campaign page's worst-runs table."""
WORST_METRIC = "max_error_rad"
"""The metric the worst runs are ranked by (the largest ‖e‖ of the run)."""
RUN_TABLE_METRICS = (
    "rms_error_rad",
    "max_error_rad",
    "max_abs_error_per_joint_rad",
    "max_torque_Nm",
    "bound_soundness",
)
"""Columns of the campaign page's table of every run."""


def read_campaign_file(path: Path) -> tuple[Path, dict[str, Any]]:
    """The campaign directory and its ``campaign.json`` (given the directory or the file)."""
    path = Path(path)
    data = read_campaign(path)
    return (path if path.is_dir() else path.parent), data


def run_file(directory: Path, record: dict[str, Any]) -> Path:
    """A campaign run's file: under the campaign's ``runs/`` when it is there (the campaign may have moved)."""
    recorded = Path(str(record.get("file", "")))
    local = directory / "runs" / recorded.name
    return local if local.exists() else recorded


def grouped_by_controller(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows (runs or aggregate rows, with ``group`` and ``controller``) with each controller's settings together.

    A campaign plans setting by setting, so its groups come interleaved
    (``ia_pb (k_r=5)``, ``asm``, ``ia_pb (k_r=15)``, ``asm`` …); shown,
    the controllers keep the order they first appear in and each one's
    settings follow it, in their own order. The sort is stable: rows of one
    group keep their order.
    """
    controllers: dict[str, int] = {}
    groups: dict[str, int] = {}
    for r in rows:
        controllers.setdefault(str(r.get("controller", r.get("group"))), len(controllers))
        groups.setdefault(str(r.get("group")), len(groups))
    return sorted(
        rows, key=lambda r: (controllers[str(r.get("controller", r.get("group")))], groups[str(r.get("group"))])
    )


def write_campaign_report(path: Path, out: Path, options: FigureOptions | None = None) -> Path:
    """Write the page of a campaign (its directory or ``campaign.json``) to ``out``; returns ``out``.

    Every table and figure shows the groups per controller (`grouped_by_controller`);
    ``options`` (``--style``, ``--size``, ``--dpi``) apply to every figure, as on the page of runs.
    """
    directory, data = read_campaign_file(path)
    records = grouped_by_controller(data["runs"])
    out = Path(out)
    ok = [r for r in records if r.get("status") == RunStatus.OK]
    firsts = first_runs(directory, records)
    names = list(firsts)
    runs = list(firsts.values())
    sections = [("Campaign", campaign_overview(data, records))]
    if runs:
        sections.append(("Setup (the first plant's runs)", setup_section(runs, names, out)))
    sections += [
        (
            "Statistics over plants",
            aggregate_section(grouped_by_controller(data.get("aggregate") or [])) + bootstrap_section(records),
        ),
        ("Distributions", distributions_section(records, options)),
        ("Drawn plants", plants_section(data, records, runs[0] if runs else None, options)),
        ("Worst runs", worst_section(directory, records, out, options)),
        ("Every run", every_run_section(directory, records, out)),
    ]
    if runs:
        sections += [("Controller constants", constants_section(runs, names)), ("Resolved spec", spec_section(runs))]
    meta = (
        f"robctl {__version__} · campaign {directory.name} · {len(records)} runs, {len(ok)} completed · "
        f"updated {data.get('updated', '?')}"
    )
    atomic_write_text(out, page(f"{data.get('spec_name', directory.name)}: campaign", meta, sections), "report")
    return out


def campaign_overview(data: dict[str, Any], records: Sequence[dict[str, Any]]) -> str:
    """The campaign in words: spec, options, plants, settings, counts per status."""
    options = data.get("options") or {}
    statuses: dict[str, int] = {}
    for r in records:
        statuses[str(r.get("status"))] = statuses.get(str(r.get("status")), 0) + 1
    items = [
        ("Spec", f"`{data.get('spec_file', '?')}` (`{data.get('spec_name', '?')}`)"),
        (
            "Plants",
            f"{len(data.get('plants') or [])} true plants drawn from the uncertainty set "
            f"(`--plants {options.get('plants', '?')}`, `--samples {options.get('samples')}`)",
        ),
        ("Settings", "; ".join(" ".join(s) or "(the spec's)" for s in data.get("settings") or [[]])),
        ("Runs", ", ".join(f"{n} {s}" for s, n in statuses.items())),
    ]
    notes = "".join(f'<p class="legend">note: {esc(n)}</p>' for n in data.get("notes") or [])
    return definition_list(items) + notes


def aggregate_section(rows: Sequence[dict[str, Any]]) -> str:
    """Median, p95 (bad side) and worst per metric and group; the best group per statistic highlighted."""
    if not rows:
        return "<p>No statistics yet.</p>"
    counts = table(
        ["controller (setting)", "runs", "completed", "diverged", "failed", "guarantee broken"],
        [
            [
                str(r["group"]),
                *[
                    Cell(
                        str(r.get(k, 0)),
                        "num" + (" fail" if r.get(k) and k in ("diverged", "failed", "violated") else ""),
                    )
                    for k in ("runs", "ok", "diverged", "failed", "violated")
                ],
            ]
            for r in rows
        ],
    )
    keys = list(dict.fromkeys(k for r in rows for k in r.get("stats", {})))
    body: list[list[Cell | str]] = []
    starts = []
    for key in keys:
        info = METRICS.get(key)
        lower = info.lower_is_better if info else True
        present = [i for i, r in enumerate(rows) if key in r.get("stats", {})]
        best = {
            stat: best_index([rows[i]["stats"][key][stat] for i in present], lower)
            for stat in ("median", "p95", "worst")
        }
        starts.append(len(body))
        best = {stat: tied_best([rows[i]["stats"][key][stat] for i in present], b) for stat, b in best.items()}
        for j, i in enumerate(present):
            values = rows[i]["stats"][key]
            body.append(
                [
                    info.label if info and j == 0 else (key if j == 0 else ""),
                    Cell(info.unit if info and j == 0 else "", "unit"),
                    str(rows[i]["group"]),
                    *[
                        Cell(format_value(values[stat]), "num best" if j in best[stat] else "num")
                        for stat in ("median", "p95", "worst")
                    ],
                ]
            )
    stats = table(["metric", "unit", "controller (setting)", "median", "p95 (bad side)", "worst"], body, starts)
    legend = '<p class="legend">Over the completed runs; the best group per metric and statistic highlighted.</p>'
    return counts + stats + legend


BOOTSTRAP_RESAMPLES = 2000
"""Resamples of the bootstrap confidence intervals (percentile method, seeded: the page is reproducible)."""
PLANT_COLUMNS = 12
"""Up to this many plants, the drawn-plants table has a column per plant (a row per generator)."""
SCATTER_PARAMETERS = 8
"""Drawn parameters plotted against the metric (those with the largest rank correlation)."""


def first_runs(directory: Path, records: Sequence[dict[str, Any]]) -> dict[str, RunData]:
    """Each group's run on the first plant it completed on, read for Setup, constants and spec (group → run)."""
    from .plots import load_for_plot

    chosen: dict[str, RunData] = {}
    for r in sorted(records, key=lambda r: (r.get("plant", 0), r.get("index", 0))):
        group = str(r.get("group"))
        if group in chosen or r.get("status") != RunStatus.OK:
            continue
        path = run_file(directory, r)
        if path.exists():
            chosen[group] = load_for_plot(path)
    order = dict.fromkeys(str(r.get("group")) for r in grouped_by_controller(records))
    return {g: chosen[g] for g in order if g in chosen}  # per controller, its settings together


def _flat_rows(records: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{**{k: v for k, v in r.items() if k != "metrics"}, **(r.get("metrics") or {})} for r in records]


def bootstrap_ci(
    values: np.ndarray,
    statistic: Any = np.median,
    level: float = 0.95,
    resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = 0,
) -> tuple[float, float]:
    """Percentile bootstrap confidence interval of ``statistic`` over ``values`` (NaN, NaN below 2 values)."""
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if values.size < 2:
        return math.nan, math.nan
    rng = np.random.default_rng(seed)
    stats = statistic(values[rng.integers(0, values.size, size=(resamples, values.size))], axis=1)
    return float(np.quantile(stats, (1 - level) / 2)), float(np.quantile(stats, (1 + level) / 2))


def bootstrap_section(records: Sequence[dict[str, Any]]) -> str:
    """Median with its 95 % bootstrap interval and n, per group and plotted metric, over the completed runs."""
    from .plots import CAMPAIGN_METRICS

    rows = _flat_rows(records)
    groups = list(dict.fromkeys(str(r["group"]) for r in rows))
    body: list[list[Cell | str]] = []
    starts = []
    for key, label, unit in CAMPAIGN_METRICS:
        starts.append(len(body))
        for j, g in enumerate(groups):
            values = np.array(
                [scalar_score(r.get(key)) for r in rows if str(r["group"]) == g and r.get("status") == RunStatus.OK],
                dtype=float,
            )
            values = values[np.isfinite(values)]
            low, high = bootstrap_ci(values)
            median = float(np.median(values)) if values.size else math.nan
            body.append(
                [
                    label if j == 0 else "",
                    Cell(unit if j == 0 else "", "unit"),
                    g,
                    Cell(str(values.size), "num"),
                    Cell(format_value(median), "num"),
                    Cell(f"[{format_value(low)}, {format_value(high)}]", "num"),
                ]
            )
    if not body:
        return ""
    note = (
        f'<p class="legend">n: completed runs of the group; interval: 95 % percentile bootstrap of the median '
        f"({BOOTSTRAP_RESAMPLES} resamples, seed 0). With few plants the interval is wide — and p95 and "
        "worst above are single runs.</p>"
    )
    return (
        "<h3>Median with a bootstrap interval</h3>"
        + table(["metric", "unit", "controller (setting)", "n", "median", "95 % interval"], body, starts)
        + note
    )


def _figure_options(options: FigureOptions | None) -> tuple[FigureOptions, int]:
    """The options of a page's figures and their dpi (default: the screen style at `REPORT_DPI`)."""
    from .plots import DEFAULT_OPTIONS

    return (options or DEFAULT_OPTIONS), int(options.dpi if options is not None else REPORT_DPI)


def distributions_section(records: Sequence[dict[str, Any]], options: FigureOptions | None = None) -> str:
    """The error distributions over plants (`robctl.plots.campaign_figure`: ECDFs below 20 plants, boxes above)."""
    from .plots import CAMPAIGN_METRICS, ECDF_BELOW, campaign_figure

    chosen, dpi = _figure_options(options)

    rows = _flat_rows(records)
    plants = len({r.get("plant") for r in rows})
    kind = (
        "empirical distribution functions, one step per plant"
        if plants < ECDF_BELOW
        else "one box per controller and setting"
    )
    return figure(
        campaign_figure(rows, CAMPAIGN_METRICS, options=chosen),
        f"Tracking-error metrics over the campaign's {plants} plants ({kind})",
        dpi=dpi,
    )


def plants_section(
    data: dict[str, Any], records: Sequence[dict[str, Any]], run: RunData | None, options: FigureOptions | None = None
) -> str:
    """Each plant's drawn coordinates δ_k ∈ [-1, 1] (per generator of the uncertainty set), then the metric
    against the parameters that matter most (`robctl.plots.parameter_scatter_figure`)."""
    plants = [p for p in data.get("plants") or [] if isinstance(p, dict)]
    if not plants:
        return "<p>No plants recorded.</p>"
    names = list((run.groups.get("uncertainty", {}).get("generator_names") if run is not None else None) or [])
    width = max(len(p.get("delta") or []) for p in plants)
    if len(names) != width:
        names = [f"δ{k + 1}" for k in range(width)]
    if len(plants) <= PLANT_COLUMNS:  # few plants: one column each, a row per generator (the page stays narrow)
        deltas = [list(p.get("delta") or []) + [None] * (width - len(p.get("delta") or [])) for p in plants]
        rows = [
            [Cell(name, "unit"), *[Cell(format_value(d[k]), "num") for d in deltas]] for k, name in enumerate(names)
        ]
        text = table(["generator", *[f"plant {p.get('index')} ({p.get('kind', '')})" for p in plants]], rows)
    else:
        rows = [
            [
                Cell(str(p.get("index")), "num"),
                str(p.get("kind", "")),
                *[Cell(format_value(v), "num") for v in (p.get("delta") or [])],
            ]
            for p in plants
        ]
        text = table(["plant", "drawn", *names], rows)
    text += (
        '<p class="legend">δ_k: the plant\'s coordinate along generator k of the uncertainty set '
        "(θ = θ_c + G δ; −1 and 1 are the set's faces).</p>"
    )
    if width:
        from .plots import parameter_scatter_figure

        chosen, dpi = _figure_options(options)
        fig = parameter_scatter_figure(
            _flat_rows(records), plants, names, "rms_error_rad", limit=SCATTER_PARAMETERS, options=chosen
        )
        if fig is not None:
            text += figure(
                fig,
                "RMS ‖e‖ of every run against the drawn coordinates (the parameters with the "
                "largest rank correlation first)",
                dpi=dpi,
            )
    return text


def worst_runs(records: Sequence[dict[str, Any]], limit: int = WORST_RUNS) -> list[dict[str, Any]]:
    """Runs that did not complete, then the completed ones with the largest `WORST_METRIC`, at most ``limit``."""
    bad = [r for r in records if r.get("status") not in (RunStatus.OK, PENDING)]
    ok = [
        r
        for r in records
        if r.get("status") == RunStatus.OK and np.isfinite(scalar_score((r.get("metrics") or {}).get(WORST_METRIC)))
    ]
    ok.sort(key=lambda r: -scalar_score(r["metrics"][WORST_METRIC]))
    return (bad + ok)[:limit]


def worst_section(
    directory: Path, records: Sequence[dict[str, Any]], out: Path, options: FigureOptions | None = None
) -> str:
    """The worst runs in a table, and the tracking error of the worst completed run of each group."""
    from .plots import load_for_plot, tracking_error_figure

    worst = worst_runs(records)
    label = METRICS[WORST_METRIC]
    rows = [
        [
            Cell(str(r.get("index")), "num"),
            str(r.get("group")),
            Cell(str(r.get("plant")), "num"),
            str(r.get("status")),
            Cell(format_value((r.get("metrics") or {}).get(WORST_METRIC)), "num"),
            shorten(str(r.get("error") or r.get("reason") or ""), 160),
            _file_cell(directory, r, out),
        ]
        for r in worst
    ]
    text = table(
        ["run", "controller (setting)", "plant", "status", f"{label.label} [{label.unit}]", "error", "file"], rows
    )
    per_group: dict[str, dict[str, Any]] = {}
    for r in worst_runs([r for r in records if r.get("status") == RunStatus.OK], len(records)):
        per_group.setdefault(str(r["group"]), r)
    order = list(dict.fromkeys(str(r.get("group")) for r in grouped_by_controller(records)))
    per_group = {g: per_group[g] for g in order if g in per_group}  # per controller, as the other sections
    runs = [load_for_plot(run_file(directory, r)) for r in per_group.values() if run_file(directory, r).exists()]
    if runs:
        from .plots import label_styles

        groups = label_styles(list(dict.fromkeys(str(r.get("group")) for r in records)))
        shown = [(g, r) for g, r in per_group.items() if run_file(directory, r).exists()]
        names = [f"{g} (plant {r['plant']})" for g, r in shown]
        styles = {name: groups[g] for name, (g, _) in zip(names, shown)}  # the group's colour, as in the distributions
        chosen, dpi = _figure_options(options)
        text += figure(
            tracking_error_figure(runs, names, styles=styles, options=chosen),
            f"Tracking error of the worst completed run of each group (by {label.label})",
            dpi=dpi,
        )
    return text


def every_run_section(directory: Path, records: Sequence[dict[str, Any]], out: Path) -> str:
    """Every run: identity, status, a few metrics (those any run has), wall time, a relative link to its file."""
    keys = [k for k in RUN_TABLE_METRICS if any((r.get("metrics") or {}).get(k) is not None for r in records)]
    headers = ["run", "controller (setting)", "plant", "status"]
    headers += [f"{METRICS[k].label} [{METRICS[k].unit}]" for k in keys]
    headers += ["wall time [s]", "file"]
    rows = []
    for r in records:
        metrics = r.get("metrics") or {}
        rows.append(
            [
                Cell(str(r.get("index")), "num"),
                str(r.get("group")),
                Cell(str(r.get("plant")), "num"),
                Cell(str(r.get("status")), "" if r.get("status") == RunStatus.OK else "fail"),
                *[Cell(format_value(metrics.get(k)), "num") for k in keys],
                Cell(format_value(r.get("wall_time_s")), "num"),
                _file_cell(directory, r, out),
            ]
        )
    return table(headers, rows, cls="sortable") + '<p class="legend">Click a column header to sort.</p>'


def _file_cell(directory: Path, record: dict[str, Any], out: Path) -> Cell:
    path = run_file(directory, record)
    if not path.exists():
        return Cell(f"{path.name} (missing)")
    return Cell(path.name, href=relative_link(path, out))
