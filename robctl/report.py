"""``robctl report``: one self-contained HTML page of runs, a comparison or a campaign.

The page of runs holds the setup in words (robot, reference, true plant,
nominal model, uncertainty set, controllers), the metrics table (units in
their own column, best value per row marked, `robctl.compare`), the
guarantee checks (bound soundness, the theoretical ultimate bound — GUUB —
against the observed one, the state box of the offline constants), the
constants per controller, the plots of `robctl.plots` (tracking error,
joints, torques, ultimate bounds, bound bands, currents and voltages; one
colour per run in all of them) and the resolved spec,
collapsible. A campaign's page holds its aggregate statistics, the
distributions over plants, the worst runs and every run with a relative
link to its file. The page fetches nothing (`robctl.report_html`).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from . import __version__
from .atomic import atomic_write_text, refuse_non_regular
from .campaign.store import read_campaign
from .compare import (
    BEST_RULE,
    Comparison,
    IncomparableRunsError,
    best_index,
    build_comparison,
    check_comparable,
    column_names,
    scalar_score,
    spec_differences,
)
from .compare import tied_best as compare_tied_best
from .errors import SpecError
from .metrics import METRICS, format_fraction, format_value
from .report_html import Cell, collapsible, definition_list, esc, figure, page, preformatted, table
from .runlog import RunData, run_spec_data
from .status import PENDING, RunStatus

if TYPE_CHECKING:
    from .plots import FigureOptions

REPORT_DPI = 110
"""Resolution of the page's embedded PNG figures unless ``--dpi`` is given."""
WORST_RUNS = 5
"""Rows of the campaign page's worst-runs table."""
WORST_METRIC = "max_error_rad"
"""The metric the worst runs are ranked by (the largest ‖e‖ of the run)."""
RUN_TABLE_METRICS = ("rms_error_rad", "max_error_rad", "max_abs_error_per_joint_rad", "max_torque_Nm",
                     "bound_soundness")
"""Columns of the campaign page's table of every run."""


def check_report_target(path: Path, option: str, force: bool = False) -> None:
    """`SpecError` unless ``path`` can be written: its directory exists and (without ``force``) it does not."""
    path = Path(path)
    if refuse_non_regular(path, option) and not force:  # a FIFO or device is refused even with force
        raise SpecError(f"{path} exists (use --force to overwrite)" if option == "--out"
                        else f"{path} exists: choose another file name", path=option)
    if path.is_dir():
        raise SpecError(f"{path} is a directory", path=option)
    if not path.parent.is_dir():
        raise SpecError(f"{path.parent}: no such directory", path=option)


# -- runs and comparisons ----------------------------------------------------------------

def write_report(paths: Sequence[Path], out: Path, comparison: Comparison | None = None,
                 allow_different: bool = False, options: FigureOptions | None = None) -> Path:
    """Write the page of run files ``paths`` to ``out``; returns ``out``.

    Parameters
    ----------
    paths : sequence of Path
        Run files (``.h5``); one or more.
    out : Path
        The HTML file.
    comparison : Comparison, optional
        The table to show (``robctl compare --report``); built from the runs' summaries otherwise.
    allow_different : bool
        Report runs whose plant or trajectory differ (a warning on the page).
    options : FigureOptions, optional
        Style, size and dpi of the figures (default: the screen style at `REPORT_DPI`).
    """
    from .plots import load_for_plot

    runs = [load_for_plot(Path(p)) for p in paths]
    problems = check_comparable(runs) if len(runs) > 1 else []
    if problems and not allow_different and comparison is None:
        raise IncomparableRunsError("; ".join(problems) + " — not a like-for-like comparison "
                                    "(pass --allow-different to report them anyway)")
    names = column_names(runs)
    if comparison is None:
        comparison = build_comparison([r.summary for r in runs], names, [str(r.path) for r in runs])
    out = Path(out)
    title = _title(runs, len(runs) > 1)
    sections = [("Setup", setup_section(runs, names, out)),
                ("Metrics", metrics_section(comparison, problems, _joint_list(runs[0]))),
                ("Guarantee checks", guarantees_section(runs, names))]
    identified = identification_section(runs)
    if identified:
        sections.append(("Identification", identified))
    sections += [("Plots", plots_section(runs, names, options)),
                ("Controller constants", constants_section(runs, names)),
                ("Resolved spec", spec_section(runs))]
    meta = (f"robctl {__version__} · {len(runs)} run{'s' if len(runs) != 1 else ''} · "
            f"created {runs[0].attrs.get('created', '?')}")
    atomic_write_text(out, page(title, meta, sections), "report")
    return out


def _joint_list(run: RunData) -> list[str]:
    names = run.attrs.get("joint_names")
    return [str(n) for n in names] if isinstance(names, list) else []


def _title(runs: Sequence[RunData], several: bool) -> str:
    spec = str(runs[0].attrs.get("spec_name", runs[0].path.stem))
    return f"{spec}: {'comparison' if several else 'run'} on {runs[0].attrs.get('robot', '?')}"


def setup_section(runs: Sequence[RunData], names: Sequence[str], out: Path) -> str:
    """The setup in words, then the files (relative links)."""
    run = runs[0]
    spec = _spec_data(run)
    items = [("Robot", _robot_words(run)), ("Reference", _reference_words(spec, run)),
             ("True plant", _plant_words(spec, run)), ("Nominal model", _nominal_words(spec, run)),
             ("Uncertainty set", _uncertainty_words(spec, run))]
    if spec.get("disturbance") is not None:
        items.append(("Disturbance", f"`disturbance: {_inline(spec['disturbance'])}`"))
    items += [(f"Controller {name}", _controller_words(r)) for name, r in zip(names, runs)]
    differ = spec_differences(runs, controllers=False) if len(runs) > 1 else {}
    if differ:  # the words above are the first run's: say where the others differ
        items.append(("Where the runs differ", "; ".join(
            f"`{key}`: " + ", ".join(f"{name} {_inline(v)}" for name, v in zip(names, values))
            for key, values in differ.items())))
    files = table(["run", "file", "status"], [[name, Cell(r.path.name, href=relative_link(r.path, out)),
                                               str(r.attrs.get("status", "?"))] for name, r in zip(names, runs)])
    return definition_list(items) + "<h3>Files</h3>" + files


def _robot_words(run: RunData) -> str:
    joints = ", ".join(run.attrs.get("joint_names") or [])
    motor = " driven by DC motors (RLED: armature current and voltage are logged)" \
        if "motors" in run.groups.get("plant", {}) else ""
    return (f"`{run.attrs.get('robot', '?')}`, {run.attrs.get('n_joints', '?')} joints ({joints}){motor}; "
            f"controller sample time {format_value(run.attrs.get('dt'))} s, "
            f"{run.attrs.get('substeps', '?')} integration substeps per sample")


def _reference_words(spec: dict[str, Any], run: RunData) -> str:
    traj = spec.get("trajectory") or {}
    kind = traj.get("kind", "?") if isinstance(traj, dict) else traj
    simulated = run.summary.get("simulated_time_s")
    return (f"`{kind}` trajectory (`trajectory: {_inline(traj)}`); "
            f"{format_value(simulated)} s simulated" if simulated is not None else f"`{kind}` trajectory")


def _plant_words(spec: dict[str, Any], run: RunData) -> str:
    plant = run.groups.get("plant", {})
    theta = np.atleast_1d(np.asarray(plant.get("theta", []), dtype=float))
    inside = "inside" if plant.get("in_set", True) else "outside"
    choice = spec.get("plant", "center")
    said = "`plant: {delta: …}`, a plant by its coordinates δ in the set (a campaign's: see Drawn plants)" \
        if isinstance(choice, dict) and "delta" in choice else f"`plant: {_inline(choice)}`"  # no digit cut off
    return f"{said} — {theta.size} dynamic parameters, {inside} the uncertainty set the controllers are told"


def _nominal_words(spec: dict[str, Any], run: RunData) -> str:
    true = np.atleast_1d(np.asarray(run.groups.get("plant", {}).get("theta", []), dtype=float))
    nominal = np.atleast_1d(np.asarray(run.groups.get("nominal", {}).get("theta", []), dtype=float))
    words = f"`nominal: {_inline(spec.get('nominal', 'center'))}` — the model the controllers use"
    if true.size and true.size == nominal.size and np.linalg.norm(true) > 0:
        rel = np.linalg.norm(nominal - true) / np.linalg.norm(true)
        words += f"; ‖θ₀ − θ‖ / ‖θ‖ = {format_value(100.0 * rel)} % against the true plant"
    return words


def _uncertainty_words(spec: dict[str, Any], run: RunData) -> str:
    unc = run.groups.get("uncertainty", {})
    generators = np.asarray(unc.get("generators", np.zeros((0, 0))), dtype=float)
    k = generators.shape[1] if generators.ndim == 2 else 0
    radius = unc.get("disturbance_radius")
    told = f"`uncertainty: {_inline(spec.get('uncertainty'))}`"
    if spec.get("identification") is not None:
        told = f"identified by the spec's `identification:` step (prior {told})"
    words = f"{told} — parameters in a zonotope of {k} generator{'s' if k != 1 else ''} about its centre"
    if radius is not None and np.any(np.asarray(radius, dtype=float) > 0):
        centre = format_value(unc.get("disturbance_center"))
        words += f"; disturbance torque within ±{format_value(radius)} N·m of {centre}"
    else:
        words += "; no disturbance bound"
    provenance = _provenance(run)
    if provenance:
        words += "; " + _provenance_words(provenance)
    return words


def _provenance(run: RunData) -> dict[str, Any]:
    """The uncertainty set's provenance (``/uncertainty`` attribute, JSON text), {} when it has none."""
    raw = run.groups.get("uncertainty", {}).get("provenance")
    if isinstance(raw, str):
        try:
            raw = json.loads(raw)
        except json.JSONDecodeError:
            return {"method": raw}
    return raw if isinstance(raw, dict) else {}


def _provenance_words(provenance: dict[str, Any]) -> str:
    """Where the set came from, in a sentence (an identified set: its data and containment)."""
    words = f"from {provenance.get('method', 'a file')}"
    data, held = provenance.get("data") or [], provenance.get("validation_data") or []
    if data:
        words += f", fitted on {len(data)} data file{'s' if len(data) != 1 else ''}"
    for key, what in (("training_containment", "training"), ("validation_containment", "validation")):
        if isinstance(provenance.get(key), (int, float)):
            words += f"; contains {format_fraction(provenance[key])} of the {what} samples"
    if held and "validation_containment" not in provenance:
        words += f" ({len(held)} validation files)"
    if provenance.get("file"):
        words += f"; written to `{Path(str(provenance['file'])).name}`"
    return words


def identification_section(runs: Sequence[RunData]) -> str:
    """The identification report of the set the runs were told, when a spec's ``identification:`` step made it.

    The sections of `robctl.report_identify.identification_sections` (the
    page of ``robctl report bounds.yaml``) under sub-headings: the set in
    words, its intervals against the prior, containment on the training and
    validation files the step collected, the test-end table and a band plot
    per data file. When the set file or its data files are not found here
    (the runs moved without them), the containment the step recorded in the
    run file's provenance; "" when no run was told an identified set.
    """
    from .report_identify import identification_sections, test_end_table

    seen: set[str] = set()
    parts = []
    for run in runs:
        provenance = _provenance(run)
        if not str(provenance.get("method", "")).startswith("robctl identify") or not provenance.get("file"):
            continue
        set_file = _beside(Path(str(provenance["file"])), run.path)
        if str(set_file) in seen:
            continue  # several controllers told the same set: one section
        seen.add(str(set_file))
        recorded = provenance.get("report") or {}
        if set_file.is_file():
            sections, _ = identification_sections(set_file, test_end=recorded.get("test_end"))
            parts.append("".join(f"<h3>{esc(h)}</h3>" + body.replace("<h3>", "<h4>").replace("</h3>", "</h4>")
                                 for h, body in sections))
            continue
        rows = [[role, Cell(format_fraction(check.get("contained_fraction")), "num")]
                for role, check in (("training", recorded.get("training")), ("validation", recorded.get("validation")))
                if isinstance(check, dict)]
        parts.append(f"<p>The set file <code>{esc(set_file)}</code> is not found here: the containment recorded "
                     "in the run file follows (intervals and band plots need the set file).</p>"
                     + (table(["data", "contained"], rows) if rows else "")
                     + "<h3>Test-end table</h3>" + test_end_table(recorded.get("test_end") or []))
    return "".join(parts)


def _beside(path: Path, run_path: Path) -> Path:
    """``path`` as recorded, or the file of that name beside the run file (the directory moved as a whole)."""
    if path.is_file():
        return path
    local = run_path.parent / path.name
    return local if local.is_file() else path


def _controller_words(run: RunData) -> str:
    params = json.loads(run.groups.get("controller", {}).get("params_json", "{}"))
    kind = params.pop("kind", run.attrs.get("controller_kind", "?"))
    params.pop("label", None)
    settings = ", ".join(f"{k} = {_inline(v)}" for k, v in params.items() if v is not None)
    return f"`{kind}` ({settings})" if settings else f"`{kind}`"


def metrics_section(comparison: Comparison, problems: Sequence[str] = (), joint_names: Sequence[str] = ()) -> str:
    """The metrics table: label, unit, one column per run; every run tied for best highlighted.

    A per-joint value is a row with its label and unit, then one sub-row
    per joint (``joint_names``), as in the terminal tables, so a joint reads
    across the runs; numbers are `format_value`'s (4 significant figures).
    """
    rows: list[list[Cell | str]] = [["status", Cell("", "unit"), *[Cell(s, "num") for s in comparison.statuses]]]
    for row in comparison.rows:
        if row.name.startswith("const."):
            continue  # the constants have their own section
        best = set(row.best_all)
        arrays = [v for v in row.values if isinstance(v, list)]
        if not arrays:
            rows.append([row.label, Cell(row.unit, "unit"), *[Cell(format_value(v), "num best" if i in best
                                                                   else "num") for i, v in enumerate(row.values)]])
            continue
        size = max(len(a) for a in arrays)
        names = list(joint_names) if len(joint_names) == size else [f"joint {j + 1}" for j in range(size)]
        rows.append([row.label, Cell(row.unit, "unit"), *[Cell("", "num") for _ in row.values]])
        for j in range(size):
            cells = [Cell(format_value(v[j]) if isinstance(v, list) and j < len(v) else "",
                          "num best" if i in best else "num") for i, v in enumerate(row.values)]
            rows.append([Cell(f"\u2003{names[j]}", "sub"), Cell("", "unit"), *cells])
    warnings = "".join(f'<p class="legend">warning: {esc(p)}</p>' for p in (*problems, *comparison.warnings))
    legend = f'<p class="legend">Highlighted, per row: {esc(BEST_RULE)}. — : not available.</p>'
    return warnings + table(["metric", "unit", *comparison.names], rows) + legend


def tied_best(values: Sequence[Any], best: int | None) -> set[int]:
    """Every index whose value scores as the best one (`robctl.compare.tied_best`); a tie marks them all."""
    return set(compare_tied_best(values, best))


def guarantee_rows(run: RunData, name: str) -> list[list[Cell | str]]:
    """Rows (controller, check, expected, observed, verdict) of one run's guarantee checks."""
    s = run.summary
    rows: list[list[Cell | str]] = []
    if "bound_soundness" in s:
        guaranteed = s.get("bound_guaranteed") is not False
        sound = float(s["bound_soundness"])
        verdict = _verdict(sound >= 1.0, guaranteed, "sampled bound: not a guarantee")
        rows.append([name, f"perturbation bound soundness ({s.get('bound_method', '?')})",
                     "1 (every sample)" if guaranteed else "— (sampling)", Cell(format_value(sound), "num"), verdict])
    if "ultimate_bound" in s:
        unit = s.get("ultimate_unit", "")
        observed = s.get("ultimate_observed")
        seen = isinstance(observed, (int, float)) and math.isfinite(observed)
        rows.append([name, f"ultimate bound (GUUB) of {s.get('ultimate_signal', '?')}",
                     f"≤ {format_value(s['ultimate_bound'])} {unit}",
                     Cell(f"{format_value(observed)} {unit}" if seen else "—", "num"),
                     _verdict(_is_true(s.get("ultimate_within_bound")), True, "") if seen else  # NaN: no pass
                     Cell("not checked: no sample after the settle time", "info")])
    if "state_box_inside" in s:
        inside = float(s["state_box_inside"])
        rows.append([name, "true (q, q̇) in the state box of the offline constants", "1 (always inside)",
                     Cell(format_value(inside), "num"),
                     Cell("pass", "pass") if inside >= 1.0 else Cell("left the box: constants not valid there",
                                                                     "fail")])
    return rows


def _is_true(value: Any) -> bool:
    """A stored yes/no that is yes (a NaN — nothing to check — is not)."""
    return isinstance(value, (bool, np.bool_)) and bool(value)


def _verdict(ok: bool, guaranteed: bool, info: str) -> Cell:
    if not guaranteed:
        return Cell(info, "info")
    return Cell("pass", "pass") if ok else Cell("FAIL", "fail")


def guarantees_section(runs: Sequence[RunData], names: Sequence[str]) -> str:
    """Bound soundness, GUUB bound against the observed one, state box; and whether the plant is in the set."""
    rows: list[list[Cell | str]] = []
    starts = []
    for run, name in zip(runs, names):
        starts.append(len(rows))
        rows += guarantee_rows(run, name)
    outside = [name for run, name in zip(runs, names) if not run.groups.get("plant", {}).get("in_set", True)]
    note = ""
    if outside:
        note = (f'<p class="legend">The true plant is outside the told uncertainty set for {esc(", ".join(outside))}: '
                "the guarantees assume it inside, so a failure here is not a contradiction.")
        if any(str(_provenance(r).get("method", "")).startswith("robctl identify") for r in runs):
            note += (" The set was identified from measured torques: reachset conformance (seed 001 §III-C) "
                     "asks it to contain every measured torque, not the true parameters, so a true plant "
                     "outside the parameter set is expected and not by itself a failure.")
        note += "</p>"
    if not rows:
        return note + ("<p>None of these controllers states a checkable guarantee "
                       "(bound, ultimate bound or state box).</p>")
    return table(["controller", "check", "expected", "observed", "verdict"], rows, starts) + note


def constants_section(runs: Sequence[RunData], names: Sequence[str]) -> str:
    """The offline constants of each controller, with their units, grouped per controller."""
    rows: list[list[Cell | str]] = []
    starts = []
    for run, name in zip(runs, names):
        group = run.groups.get("controller", {})
        units = json.loads(group.get("constant_units_json", "{}"))
        constants = [(k.removeprefix("const."), v) for k, v in group.items() if k.startswith("const.")]
        starts.append(len(rows))
        rows += [[name if j == 0 else "", key, Cell(units.get(key, ""), "unit"), Cell(format_value(v), "num")]
                 for j, (key, v) in enumerate(constants)]
    if not rows:
        return "<p>No offline constants.</p>"
    return table(["controller", "constant", "unit", "value"], rows, starts)


def plots_section(runs: Sequence[RunData], names: Sequence[str], options: FigureOptions | None = None) -> str:
    """The figures of `robctl.plots.run_figures`: one colour per run in all of them.

    Tracking error (ε band, settle time), joints against the reference,
    torques (limits, saturation), currents and voltages (motor-driven),
    ultimate bounds, and each bounding run's bound band.
    """
    from .plots import DEFAULT_OPTIONS, run_figures

    chosen = options or DEFAULT_OPTIONS
    dpi = chosen.dpi if options is not None else REPORT_DPI
    return "".join(figure(make(), caption, dpi=dpi) for _, caption, make in run_figures(runs, names, chosen))


def spec_section(runs: Sequence[RunData]) -> str:
    """The resolved spec of each distinct spec among the runs, collapsible."""
    seen: dict[str, list[str]] = {}
    for run in runs:
        seen.setdefault(str(run.attrs.get("spec_yaml", "")), []).append(run.path.name)
    several = len(seen) > 1
    return "".join(collapsible(f"resolved spec{' of ' + ', '.join(files) if several else ''} (YAML, click to open)",
                               preformatted(text)) for text, files in seen.items())


def _spec_data(run: RunData) -> dict[str, Any]:
    return run_spec_data(run)  # the bounded loader: an alias bomb in a run file is refused


def _inline(value: Any) -> str:
    """Compact YAML-like text of a spec value."""
    if isinstance(value, str):
        return value
    return _shorten(json.dumps(value, ensure_ascii=False, default=str).replace('"', ""), 160)


def _shorten(text: str, limit: int) -> str:
    return text if len(text) <= limit else text[:limit - 1] + "…"


def relative_link(target: Path, page_path: Path) -> str:
    """``target`` relative to the page's directory (a relative link keeps working if both move together)."""
    return Path(os.path.relpath(Path(target).resolve(), Path(page_path).resolve().parent)).as_posix()


# -- campaigns ---------------------------------------------------------------------------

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
    return sorted(rows, key=lambda r: (controllers[str(r.get("controller", r.get("group")))],
                                       groups[str(r.get("group"))]))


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
    sections += [("Statistics over plants", aggregate_section(grouped_by_controller(data.get("aggregate") or []))
                  + bootstrap_section(records)),
                 ("Distributions", distributions_section(records, options)),
                 ("Drawn plants", plants_section(data, records, runs[0] if runs else None, options)),
                 ("Worst runs", worst_section(directory, records, out, options)),
                 ("Every run", every_run_section(directory, records, out))]
    if runs:
        sections += [("Controller constants", constants_section(runs, names)), ("Resolved spec", spec_section(runs))]
    meta = (f"robctl {__version__} · campaign {directory.name} · {len(records)} runs, {len(ok)} completed · "
            f"updated {data.get('updated', '?')}")
    atomic_write_text(out, page(f"{data.get('spec_name', directory.name)}: campaign", meta, sections), "report")
    return out


def campaign_overview(data: dict[str, Any], records: Sequence[dict[str, Any]]) -> str:
    """The campaign in words: spec, options, plants, settings, counts per status."""
    options = data.get("options") or {}
    statuses: dict[str, int] = {}
    for r in records:
        statuses[str(r.get("status"))] = statuses.get(str(r.get("status")), 0) + 1
    items = [("Spec", f"`{data.get('spec_file', '?')}` (`{data.get('spec_name', '?')}`)"),
             ("Plants", f"{len(data.get('plants') or [])} true plants drawn from the uncertainty set "
                        f"(`--plants {options.get('plants', '?')}`, `--samples {options.get('samples')}`)"),
             ("Settings", "; ".join(" ".join(s) or "(the spec's)" for s in data.get("settings") or [[]])),
             ("Runs", ", ".join(f"{n} {s}" for s, n in statuses.items()))]
    notes = "".join(f'<p class="legend">note: {esc(n)}</p>' for n in data.get("notes") or [])
    return definition_list(items) + notes


def aggregate_section(rows: Sequence[dict[str, Any]]) -> str:
    """Median, p95 (bad side) and worst per metric and group; the best group per statistic highlighted."""
    if not rows:
        return "<p>No statistics yet.</p>"
    counts = table(["controller (setting)", "runs", "completed", "diverged", "failed", "guarantee broken"],
                   [[str(r["group"]), *[Cell(str(r.get(k, 0)), "num" + (" fail" if r.get(k) and k in
                                                                       ("diverged", "failed", "violated") else ""))
                                        for k in ("runs", "ok", "diverged", "failed", "violated")]] for r in rows])
    keys = list(dict.fromkeys(k for r in rows for k in r.get("stats", {})))
    body: list[list[Cell | str]] = []
    starts = []
    for key in keys:
        info = METRICS.get(key)
        lower = info.lower_is_better if info else True
        present = [i for i, r in enumerate(rows) if key in r.get("stats", {})]
        best = {stat: best_index([rows[i]["stats"][key][stat] for i in present], lower)
                for stat in ("median", "p95", "worst")}
        starts.append(len(body))
        best = {stat: tied_best([rows[i]["stats"][key][stat] for i in present], b) for stat, b in best.items()}
        for j, i in enumerate(present):
            values = rows[i]["stats"][key]
            body.append([info.label if info and j == 0 else (key if j == 0 else ""),
                         Cell(info.unit if info and j == 0 else "", "unit"), str(rows[i]["group"]),
                         *[Cell(format_value(values[stat]), "num best" if j in best[stat] else "num")
                           for stat in ("median", "p95", "worst")]])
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


def bootstrap_ci(values: np.ndarray, statistic: Any = np.median, level: float = 0.95,
                 resamples: int = BOOTSTRAP_RESAMPLES, seed: int = 0) -> tuple[float, float]:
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
            values = np.array([scalar_score(r.get(key)) for r in rows if str(r["group"]) == g
                               and r.get("status") == RunStatus.OK], dtype=float)
            values = values[np.isfinite(values)]
            low, high = bootstrap_ci(values)
            median = float(np.median(values)) if values.size else math.nan
            body.append([label if j == 0 else "", Cell(unit if j == 0 else "", "unit"), g,
                         Cell(str(values.size), "num"), Cell(format_value(median), "num"),
                         Cell(f"[{format_value(low)}, {format_value(high)}]", "num")])
    if not body:
        return ""
    note = (f'<p class="legend">n: completed runs of the group; interval: 95 % percentile bootstrap of the median '
            f"({BOOTSTRAP_RESAMPLES} resamples, seed 0). With few plants the interval is wide — and p95 and "
            "worst above are single runs.</p>")
    return "<h3>Median with a bootstrap interval</h3>" + table(
        ["metric", "unit", "controller (setting)", "n", "median", "95 % interval"], body, starts) + note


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
    kind = "empirical distribution functions, one step per plant" if plants < ECDF_BELOW else \
        "one box per controller and setting"
    return figure(campaign_figure(rows, CAMPAIGN_METRICS, options=chosen),
                  f"Tracking-error metrics over the campaign's {plants} plants ({kind})", dpi=dpi)


def plants_section(data: dict[str, Any], records: Sequence[dict[str, Any]], run: RunData | None,
                   options: FigureOptions | None = None) -> str:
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
        rows = [[Cell(name, "unit"), *[Cell(format_value(d[k]), "num") for d in deltas]]
                for k, name in enumerate(names)]
        text = table(["generator", *[f"plant {p.get('index')} ({p.get('kind', '')})" for p in plants]], rows)
    else:
        rows = [[Cell(str(p.get("index")), "num"), str(p.get("kind", "")),
                 *[Cell(format_value(v), "num") for v in (p.get("delta") or [])]] for p in plants]
        text = table(["plant", "drawn", *names], rows)
    text += ('<p class="legend">δ_k: the plant\'s coordinate along generator k of the uncertainty set '
             "(θ = θ_c + G δ; −1 and 1 are the set\'s faces).</p>")
    if width:
        from .plots import parameter_scatter_figure

        chosen, dpi = _figure_options(options)
        fig = parameter_scatter_figure(_flat_rows(records), plants, names, "rms_error_rad",
                                       limit=SCATTER_PARAMETERS, options=chosen)
        if fig is not None:
            text += figure(fig, "RMS ‖e‖ of every run against the drawn coordinates (the parameters with the "
                                "largest rank correlation first)", dpi=dpi)
    return text


def worst_runs(records: Sequence[dict[str, Any]], limit: int = WORST_RUNS) -> list[dict[str, Any]]:
    """Runs that did not complete, then the completed ones with the largest `WORST_METRIC`, at most ``limit``."""
    bad = [r for r in records if r.get("status") not in (RunStatus.OK, PENDING)]
    ok = [r for r in records if r.get("status") == RunStatus.OK
          and np.isfinite(scalar_score((r.get("metrics") or {}).get(WORST_METRIC)))]
    ok.sort(key=lambda r: -scalar_score(r["metrics"][WORST_METRIC]))
    return (bad + ok)[:limit]


def worst_section(directory: Path, records: Sequence[dict[str, Any]], out: Path,
                  options: FigureOptions | None = None) -> str:
    """The worst runs in a table, and the tracking error of the worst completed run of each group."""
    from .plots import load_for_plot, tracking_error_figure

    worst = worst_runs(records)
    label = METRICS[WORST_METRIC]
    rows = [[Cell(str(r.get("index")), "num"), str(r.get("group")), Cell(str(r.get("plant")), "num"),
             str(r.get("status")), Cell(format_value((r.get("metrics") or {}).get(WORST_METRIC)), "num"),
             _shorten(str(r.get("error") or r.get("reason") or ""), 160), _file_cell(directory, r, out)]
            for r in worst]
    text = table(["run", "controller (setting)", "plant", "status", f"{label.label} [{label.unit}]", "error",
                  "file"], rows)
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
        text += figure(tracking_error_figure(runs, names, styles=styles, options=chosen),
                       f"Tracking error of the worst completed run of each group (by {label.label})", dpi=dpi)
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
        rows.append([Cell(str(r.get("index")), "num"), str(r.get("group")), Cell(str(r.get("plant")), "num"),
                     Cell(str(r.get("status")), "" if r.get("status") == RunStatus.OK else "fail"),
                     *[Cell(format_value(metrics.get(k)), "num") for k in keys],
                     Cell(format_value(r.get("wall_time_s")), "num"), _file_cell(directory, r, out)])
    return table(headers, rows, cls="sortable") + '<p class="legend">Click a column header to sort.</p>'


def _file_cell(directory: Path, record: dict[str, Any], out: Path) -> Cell:
    path = run_file(directory, record)
    if not path.exists():
        return Cell(f"{path.name} (missing)")
    return Cell(path.name, href=relative_link(path, out))
