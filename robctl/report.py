"""``robctl report``: one self-contained HTML page of runs or a comparison (campaigns: `robctl.report_campaign`).

The page of runs holds the setup in words (robot, reference, true plant,
nominal model, uncertainty set, controllers), the metrics table (units in
their own column, best value per row marked, `robctl.comparison`), the
guarantee checks (bound soundness, the theoretical ultimate bound — GUUB —
against the observed one, the state box of the offline constants), the
constants per controller, the plots of `robctl.plots` (tracking error,
joints, torques, ultimate bounds, bound bands, currents and voltages; one
colour per run in all of them) and the resolved spec,
collapsible; with a spec's identification step, the identification
sections (`robctl.report_identify`). The page fetches nothing
(`robctl.report_html`).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import __version__
from .atomic import atomic_write_text, refuse_non_regular
from .comparison import (
    BEST_RULE,
    Comparison,
    IncomparableRunsError,
    build_comparison,
    check_comparable,
    column_names,
    spec_differences,
)
from .comparison import tied_best as compare_tied_best
from .errors import SpecError
from .metrics import format_fraction, format_value
from .report_html import Cell, collapsible, definition_list, esc, figure, page, preformatted, table
from .runlog import RunData, run_spec_data

if TYPE_CHECKING:
    from .plots import FigureOptions

REPORT_DPI = 110
"""Resolution of the page's embedded PNG figures unless ``--dpi`` is given."""


def check_report_target(path: Path, option: str, force: bool = False) -> None:
    """`SpecError` unless ``path`` can be written: its directory exists and (without ``force``) it does not."""
    path = Path(path)
    if refuse_non_regular(path, option) and not force:  # a FIFO or device is refused even with force
        raise SpecError(
            f"{path} exists (use --force to overwrite)"
            if option == "--out"
            else f"{path} exists: choose another file name",
            path=option,
        )
    if path.is_dir():
        raise SpecError(f"{path} is a directory", path=option)
    if not path.parent.is_dir():
        raise SpecError(f"{path.parent}: no such directory", path=option)


# -- runs and comparisons ----------------------------------------------------------------


def write_report(
    paths: Sequence[Path],
    out: Path,
    comparison: Comparison | None = None,
    allow_different: bool = False,
    options: FigureOptions | None = None,
) -> Path:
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
        raise IncomparableRunsError(
            "; ".join(problems) + " — not a like-for-like comparison (pass --allow-different to report them anyway)"
        )
    names = column_names(runs)
    if comparison is None:
        comparison = build_comparison([r.summary for r in runs], names, [str(r.path) for r in runs])
    out = Path(out)
    title = _title(runs, len(runs) > 1)
    sections = [
        ("Setup", setup_section(runs, names, out)),
        ("Metrics", metrics_section(comparison, problems, _joint_list(runs[0]))),
        ("Guarantee checks", guarantees_section(runs, names)),
    ]
    identified = identification_section(runs)
    if identified:
        sections.append(("Identification", identified))
    sections += [
        ("Plots", plots_section(runs, names, options)),
        ("Controller constants", constants_section(runs, names)),
        ("Resolved spec", spec_section(runs)),
    ]
    meta = (
        f"robctl {__version__} · {len(runs)} run{'s' if len(runs) != 1 else ''} · "
        f"created {runs[0].attrs.get('created', '?')}"
    )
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
    items = [
        ("Robot", _robot_words(run)),
        ("Reference", _reference_words(spec, run)),
        ("True plant", _plant_words(spec, run)),
        ("Nominal model", _nominal_words(spec, run)),
        ("Uncertainty set", _uncertainty_words(spec, run)),
    ]
    if spec.get("disturbance") is not None:
        items.append(("Disturbance", f"`disturbance: {_inline(spec['disturbance'])}`"))
    items += [(f"Controller {name}", _controller_words(r)) for name, r in zip(names, runs)]
    differ = spec_differences(runs, controllers=False) if len(runs) > 1 else {}
    if differ:  # the words above are the first run's: say where the others differ
        items.append(
            (
                "Where the runs differ",
                "; ".join(
                    f"`{key}`: " + ", ".join(f"{name} {_inline(v)}" for name, v in zip(names, values))
                    for key, values in differ.items()
                ),
            )
        )
    files = table(
        ["run", "file", "status"],
        [
            [name, Cell(r.path.name, href=relative_link(r.path, out)), str(r.attrs.get("status", "?"))]
            for name, r in zip(names, runs)
        ],
    )
    return definition_list(items) + "<h3>Files</h3>" + files


def _robot_words(run: RunData) -> str:
    joints = ", ".join(run.attrs.get("joint_names") or [])
    motor = (
        " driven by DC motors (RLED: armature current and voltage are logged)"
        if "motors" in run.groups.get("plant", {})
        else ""
    )
    return (
        f"`{run.attrs.get('robot', '?')}`, {run.attrs.get('n_joints', '?')} joints ({joints}){motor}; "
        f"controller sample time {format_value(run.attrs.get('dt'))} s, "
        f"{run.attrs.get('substeps', '?')} integration substeps per sample"
    )


def _reference_words(spec: dict[str, Any], run: RunData) -> str:
    traj = spec.get("trajectory") or {}
    kind = traj.get("kind", "?") if isinstance(traj, dict) else traj
    simulated = run.summary.get("simulated_time_s")
    return (
        f"`{kind}` trajectory (`trajectory: {_inline(traj)}`); {format_value(simulated)} s simulated"
        if simulated is not None
        else f"`{kind}` trajectory"
    )


def _plant_words(spec: dict[str, Any], run: RunData) -> str:
    plant = run.groups.get("plant", {})
    theta = np.atleast_1d(np.asarray(plant.get("theta", []), dtype=float))
    inside = "inside" if plant.get("in_set", True) else "outside"
    choice = spec.get("plant", "center")
    said = (
        "`plant: {delta: …}`, a plant by its coordinates δ in the set (a campaign's: see Drawn plants)"
        if isinstance(choice, dict) and "delta" in choice
        else f"`plant: {_inline(choice)}`"
    )  # no digit cut off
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
    per data file, the test selection's tests (``identification.select``).
    When the set file or its data files are not found here (the runs moved
    without them), what the step recorded in the run file's provenance (the
    containment, the test-end table, the test selection); "" when no run was
    told an identified set.
    """
    from .report_identify import identification_sections, selection_section, test_end_table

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
            parts.append(
                "".join(
                    f"<h3>{esc(h)}</h3>" + body.replace("<h3>", "<h4>").replace("</h3>", "</h4>")
                    for h, body in sections
                )
            )
            continue
        rows = [
            [role, Cell(format_fraction(check.get("contained_fraction")), "num")]
            for role, check in (("training", recorded.get("training")), ("validation", recorded.get("validation")))
            if isinstance(check, dict)
        ]
        parts.append(
            f"<p>The set file <code>{esc(set_file)}</code> is not found here: the containment recorded "
            "in the run file follows (intervals and band plots need the set file).</p>"
            + (table(["data", "contained"], rows) if rows else "")
            + "<h3>Test-end table</h3>"
            + test_end_table(recorded.get("test_end") or [])
            + (f"<h3>Test selection</h3>{selection_section(recorded['select'])}" if recorded.get("select") else "")
        )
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
            rows.append(
                [
                    row.label,
                    Cell(row.unit, "unit"),
                    *[Cell(format_value(v), "num best" if i in best else "num") for i, v in enumerate(row.values)],
                ]
            )
            continue
        size = max(len(a) for a in arrays)
        names = list(joint_names) if len(joint_names) == size else [f"joint {j + 1}" for j in range(size)]
        rows.append([row.label, Cell(row.unit, "unit"), *[Cell("", "num") for _ in row.values]])
        for j in range(size):
            cells = [
                Cell(
                    format_value(v[j]) if isinstance(v, list) and j < len(v) else "", "num best" if i in best else "num"
                )
                for i, v in enumerate(row.values)
            ]
            rows.append([Cell(f"\u2003{names[j]}", "sub"), Cell("", "unit"), *cells])
    warnings = "".join(f'<p class="legend">warning: {esc(p)}</p>' for p in (*problems, *comparison.warnings))
    legend = f'<p class="legend">Highlighted, per row: {esc(BEST_RULE)}. — : not available.</p>'
    return warnings + table(["metric", "unit", *comparison.names], rows) + legend


def tied_best(values: Sequence[Any], best: int | None) -> set[int]:
    """Every index whose value scores as the best one (`robctl.comparison.tied_best`); a tie marks them all."""
    return set(compare_tied_best(values, best))


def guarantee_rows(run: RunData, name: str) -> list[list[Cell | str]]:
    """Rows (controller, check, expected, observed, verdict) of one run's guarantee checks."""
    s = run.summary
    rows: list[list[Cell | str]] = []
    if "bound_soundness" in s:
        guaranteed = s.get("bound_guaranteed") is not False
        sound = float(s["bound_soundness"])
        verdict = _verdict(sound >= 1.0, guaranteed, "sampled bound: not a guarantee")
        rows.append(
            [
                name,
                f"perturbation bound soundness ({s.get('bound_method', '?')})",
                "1 (every sample)" if guaranteed else "— (sampling)",
                Cell(format_value(sound), "num"),
                verdict,
            ]
        )
    if "ultimate_bound" in s:
        unit = s.get("ultimate_unit", "")
        observed = s.get("ultimate_observed")
        seen = isinstance(observed, (int, float)) and math.isfinite(observed)
        rows.append(
            [
                name,
                f"ultimate bound (GUUB) of {s.get('ultimate_signal', '?')}",
                f"≤ {format_value(s['ultimate_bound'])} {unit}",
                Cell(f"{format_value(observed)} {unit}" if seen else "—", "num"),
                _verdict(_is_true(s.get("ultimate_within_bound")), True, "")
                if seen
                # NaN: no pass
                else Cell("not checked: no sample after the settle time", "info"),
            ]
        )
    if "state_box_inside" in s:
        inside = float(s["state_box_inside"])
        rows.append(
            [
                name,
                "true (q, q̇) in the state box of the offline constants",
                "1 (always inside)",
                Cell(format_value(inside), "num"),
                Cell("pass", "pass") if inside >= 1.0 else Cell("left the box: constants not valid there", "fail"),
            ]
        )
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
        note = (
            f'<p class="legend">The true plant is outside the told uncertainty set for {esc(", ".join(outside))}: '
            "the guarantees assume it inside, so a failure here is not a contradiction."
        )
        if any(str(_provenance(r).get("method", "")).startswith("robctl identify") for r in runs):
            note += (
                " The set was identified from measured torques: reachset conformance (seed 001 §III-C) "
                "asks it to contain every measured torque, not the true parameters, so a true plant "
                "outside the parameter set is expected and not by itself a failure."
            )
        note += "</p>"
    if not rows:
        return note + (
            "<p>None of these controllers states a checkable guarantee (bound, ultimate bound or state box).</p>"
        )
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
        rows += [
            [name if j == 0 else "", key, Cell(units.get(key, ""), "unit"), Cell(format_value(v), "num")]
            for j, (key, v) in enumerate(constants)
        ]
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
    return "".join(
        collapsible(
            f"resolved spec{' of ' + ', '.join(files) if several else ''} (YAML, click to open)", preformatted(text)
        )
        for text, files in seen.items()
    )


def _spec_data(run: RunData) -> dict[str, Any]:
    return run_spec_data(run)  # the bounded loader: an alias bomb in a run file is refused


def _inline(value: Any) -> str:
    """Compact YAML-like text of a spec value."""
    if isinstance(value, str):
        return value
    return shorten(json.dumps(value, ensure_ascii=False, default=str).replace('"', ""), 160)


def shorten(text: str, limit: int) -> str:
    return text if len(text) <= limit else text[: limit - 1] + "…"


def relative_link(target: Path, page_path: Path) -> str:
    """``target`` relative to the page's directory (a relative link keeps working if both move together)."""
    return Path(os.path.relpath(Path(target).resolve(), Path(page_path).resolve().parent)).as_posix()
