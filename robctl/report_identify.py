"""``robctl report bounds.yaml [DATA...]``: one self-contained HTML page of an identified uncertainty set.

The page holds the set's provenance (method, data with SHA-256, filter,
solver), the identified intervals of every generator (centre ± radius, in
the parameter's unit) beside the width of the prior where the set file
records none (a zero radius: not excited, kept at the prior), the
containment of the measured torques in the set's predicted interval on
every data file — the training files named in the provenance, then the
``DATA`` given (validation) — and the band plot of seed 001 Fig. 6 for
every data file (`robctl.plots_identify.torque_interval_figure`). The
numbers come from `robctl.identification` (`check_conformance`), the same as
``robctl identify --check``.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from .atomic import atomic_write_text
from .errors import SpecError
from .metrics import format_fraction, format_value
from .report_html import Cell, collapsible, definition_list, esc, figure, page, preformatted, table


def write_identification_report(set_path: Path, data: Sequence[Path], out: Path) -> Path:
    """Write the page of the identified set ``set_path`` checked on its training files and ``data``.

    Parameters
    ----------
    set_path : Path
        An uncertainty file written by ``robctl identify --out`` (with provenance).
    data : sequence of Path
        More data files (validation): run files, CSV, bags.
    out : Path
        The HTML file.

    Raises
    ------
    SpecError
        The file is not an identified set, or no data file can be read.
    """
    set_path = Path(set_path)
    sections, checked = identification_sections(set_path, data)
    meta = f"robctl {__version__} · identified set {set_path.name} · {checked} data file(s)"
    robot = _read_set(set_path)[0].get("robot")
    atomic_write_text(Path(out), page(f"{robot}: identified uncertainty set", meta, sections), "report")
    return Path(out)


def _read_set(set_path: Path) -> tuple[dict[str, Any], str]:
    """The set file's mapping and text; `SpecError` unless it is an uncertainty file (robot and parameters)."""
    import yaml

    text = set_path.read_text(encoding="utf-8")
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise SpecError(f"not a YAML file: {err}", file=str(set_path)) from None
    if not isinstance(raw, dict) or "parameters" not in raw or "robot" not in raw:
        raise SpecError("not a robctl uncertainty file (no robot and parameters)", file=str(set_path))
    return raw, text


def identification_sections(
    set_path: Path, data: Sequence[Path] = (), test_end: Sequence[dict[str, Any]] | None = None
) -> tuple[list[tuple[str, str]], int]:
    """The sections of an identified set's page, and how many data files were checked.

    The set in words (provenance), its intervals against the prior, the
    containment on the training files and the validation files named in
    its provenance and on ``data`` (given), the test-end table, and a band
    plot per data file. `robctl.report` puts the same sections in the run
    report of a spec with an ``identification:`` step.

    Parameters
    ----------
    set_path : Path
        The uncertainty file (``robctl identify --out``, or the file a spec's step wrote).
    data : sequence of Path
        More data files to check (role "given").
    test_end : sequence of dict, optional
        The test-end rows (the fit report's ``test_end``); default: the set provenance's ``report.test_end``.
    """

    import robctl.identification as ident

    from .identification import DerivativeFilter
    from .uncertainty import load_uncertainty_file

    raw, text = _read_set(set_path)
    provenance = raw.get("provenance") or {}
    robot = ident.resolve_data_robot([], str(raw["robot"]))
    uset = load_uncertainty_file(set_path, robot)
    filt = DerivativeFilter(**(provenance.get("filter") or {}))
    stride = int(provenance.get("stride", 1) or 1)
    named = [
        ("training", _beside(Path(str(d.get("file"))), set_path))
        for d in provenance.get("data") or []
        if isinstance(d, dict)
    ]
    named += [
        ("validation", _beside(Path(str(d.get("file"))), set_path))
        for d in provenance.get("validation_data") or []
        if isinstance(d, dict)
    ]
    files, seen = [], set()
    for role, path in [(r, p) for r, p in named if p.exists()] + [("given", Path(p)) for p in data]:
        key = path.resolve()
        if key not in seen:  # a validation file also given on the command line is checked once
            seen.add(key)
            files.append((role, path))
    missing = [p for _, p in named if not p.exists()]
    checks = []
    for role, path in files:
        samples = ident.prepare_samples([path], robot, filt, stride)
        report = ident.check_conformance(uset, robot, samples)
        lower, upper = ident.predicted_interval(uset, ident.regressor_stack(robot, samples))
        checks.append((role, path, samples, report, lower, upper))
    if test_end is None:
        test_end = (provenance.get("report") or {}).get("test_end") or []
    recorded = provenance.get("report") or {}
    sections = [
        ("Identified set", _set_words(raw, provenance, set_path, missing)),
        (
            "Intervals",
            prior_table(recorded.get("generators") or [], recorded.get("disturbance") or []) + _intervals(raw, uset),
        ),
        ("Containment", _containment(checks)),
        ("Test-end table", test_end_table(test_end)),
        *([("Test selection", selection_section(recorded["select"]))] if recorded.get("select") else []),
        ("Band plots", _bands(checks, robot)),
        ("Set file", collapsible(set_path.name, preformatted(text))),
    ]
    return sections, len(checks)


def prior_table(generators: Sequence[dict[str, Any]], disturbance: Sequence[dict[str, Any]]) -> str:
    """Each excited generator's identified interval against its prior, then the disturbance per joint.

    The rows of the fit report (``robctl identify``'s "identified vs prior"
    table), recorded in the set's provenance; "" when it records none.
    The last column is the identified width as a share of the prior's.
    """
    rows = []
    for g in [
        *generators,
        *[{**d, "parameter": f"disturbance, {d.get('joint')}", "unit": "N·m", "excited": True} for d in disturbance],
    ]:
        if not g.get("excited", True):
            continue
        lo, hi, plo, phi = (g.get(k) for k in ("lower", "upper", "prior_lower", "prior_upper"))
        share = (hi - lo) / (phi - plo) if None not in (lo, hi, plo, phi) and phi > plo else None
        rows.append(
            [
                str(g.get("parameter")),
                Cell(str(g.get("unit", "")), "unit"),
                Cell(_interval(lo, hi), "num"),
                Cell(_interval(plo, phi), "num"),
                Cell(format_fraction(share), "num"),
            ]
        )
    if not rows:
        return ""
    skipped = sum(not g.get("excited", True) for g in generators)
    legend = "<p class=\"legend\">Width: the identified interval's width as a share of the prior's."
    legend += f" {skipped} generator(s) not excited by the data (kept at the prior, not shown)." if skipped else ""
    return (
        "<h3>Identified against the prior</h3>"
        + table(["generator", "unit", "identified", "prior", "width"], rows)
        + legend
        + "</p><h3>The set's parameters</h3>"
    )


def _interval(lo: float | None, hi: float | None) -> str:
    """``[lo, hi]``, an unbounded side as ∓∞ (as the terminal's)."""
    return f"[{'−∞' if lo is None else format_value(float(lo))}, {'+∞' if hi is None else format_value(float(hi))}]"


def _beside(path: Path, set_path: Path) -> Path:
    """A data file as recorded, or the file of that name beside the set (the directory moved as a whole)."""
    local = set_path.parent / path.name
    return local if not path.exists() and local.exists() else path


def test_end_table(rows: Sequence[dict[str, Any]]) -> str:
    """The test-end criterion of seed 001 §IV (the fit on the first L samples), as ``robctl identify`` prints it."""
    if not rows:
        return (
            "<p>Not computed (<code>robctl identify --test-end N</code>, or the step's "
            "<code>identification.fit.test_end_levels</code>).</p>"
        )
    body = [
        [
            Cell(str(r.get("samples")), "num"),
            Cell(format_value(r.get("mean_width")), "num"),
            Cell(format_value(r.get("disturbance_radius_sum")), "num"),
            Cell(format_fraction(r.get("contained_fraction_all")), "num"),
        ]
        for r in rows
    ]
    legend = (
        '<p class="legend">Each row fits the set on the first L samples only and checks it on all of them: '
        "when the containment stops growing, more data of the same kind adds little (seed 001 §IV).</p>"
    )
    return table(["L", "mean width per joint [N·m]", "Σ d_r [N·m]", "all samples inside"], body) + legend


def selection_section(block: dict[str, Any]) -> str:
    """The tests of an ``identification.select`` step and why it stopped (the report's ``select`` block).

    One row per test: index, origin, parameters, P(violation) when chosen,
    the objective when it ran (the set of that moment's worst normalised
    violation on its samples; > 0: falsified), violated, added to the
    training data, and the objective against the final set; then the stop
    line (reason, tests, max and mean P(violation) over the space).
    """
    units = {d.get("name"): d.get("unit", "") for d in block.get("dimensions") or []}
    rows = []
    for t in block.get("tests") or []:
        parameters = ", ".join(
            f"{name} = {format_value(value)}" + (f" {units[name]}" if units.get(name) else "")
            for name, value in (t.get("parameters") or {}).items()
        )
        rows.append(
            [
                Cell(str(t.get("index")), "num"),
                str(t.get("origin")),
                parameters,
                Cell(format_value(t.get("probability_when_chosen")), "num"),
                Cell(format_value(t.get("objective_when_run")), "num"),
                Cell("yes", "fail") if t.get("violated") else Cell("no", "pass"),
                "yes" if t.get("added") else "no",
                Cell(format_value(t.get("objective")), "num"),
            ]
        )
    stop = block.get("stop") or {}
    first = block.get("first_violation")
    words = (
        f"<p>Stopped by <b>{esc(str(stop.get('reason')))}</b> after {esc(str(stop.get('tests')))} tests "
        f"(budget {esc(str(block.get('budget')))}, {esc(str(block.get('initial')))} Sobol tests first, "
        f"{esc(str(block.get('batch')))} per round, selection {esc(str(block.get('kind')))}, seed "
        f"{esc(str(block.get('seed')))}): max P(violation) over the space "
        f"{format_value(stop.get('max_probability'))} (the rule stops below "
        f"{format_value(block.get('stop_probability'))}), mean P(violation) "
        f"{format_value(stop.get('mean_probability'))}; first violation "
        + (f"test #{first - 1}" if first else "none")
        + ".</p>"
    )
    legend = (
        '<p class="legend">Objective: the worst normalised excess of the measured torque over the set\'s '
        "predicted interval on the test's samples (&gt; 0: the test falsifies the set), against the set when "
        "the test ran and against the final set. A violating test's data join the training set and the set "
        "is refitted (seed 001 §IV: tests chosen by Bayesian optimisation, stopped on the probability of a "
        "failing test).</p>"
    )
    headers = ["#", "origin", "parameters", "P(violation) when chosen", "objective when run", "violated", "added"]
    return words + table([*headers, "objective, final set"], rows) + legend


def _set_words(raw: dict[str, Any], provenance: dict[str, Any], path: Path, missing: Sequence[Path]) -> str:
    solver = provenance.get("solver") or {}
    items = [
        ("File", f"`{path}`"),
        ("Robot", f"`{raw.get('robot')}`"),
        ("Method", str(provenance.get("method", "—"))),
        ("Structure", str(provenance.get("structure", "—"))),
        (
            "Fit",
            f"norm {provenance.get('norm', '?')}, safety factor {provenance.get('safety_factor', '?')}, "
            f"objective {format_value(provenance.get('objective'))} {provenance.get('objective_unit', '')}",
        ),
        (
            "Filter",
            ", ".join(f"{k} = {v}" for k, v in (provenance.get("filter") or {}).items() if v is not None)
            + f"; stride {provenance.get('stride', 1)}",
        ),
        (
            "Solver",
            f"{solver.get('name', '?')} ({solver.get('status', '?')}, {solver.get('method', '?')}, "
            f"{solver.get('rounds', '?')} rounds, {solver.get('rows', '?')} of "
            f"{solver.get('total_rows', '?')} rows)",
        ),
        (
            "Training data",
            "; ".join(
                f"`{d.get('file')}` ({d.get('samples')} samples, sha256 {str(d.get('sha256', ''))[:12]})"
                for d in provenance.get("data") or []
            )
            or "—",
        ),
    ]
    if missing:
        items.append(("Not found here", ", ".join(f"`{p}`" for p in missing) + " — its containment is not recomputed"))
    return definition_list(items)


def _intervals(raw: dict[str, Any], uset: Any) -> str:
    """Each generator: the parameters it moves and their interval centre ± radius."""
    center = raw["parameters"].get("center") or {}
    rows = []
    for g in raw["parameters"].get("generators") or []:
        column = g.get("column") or {}
        for j, (name, step) in enumerate(column.items()):
            c = float(center.get(name, 0.0))
            r = abs(float(step))
            rows.append(
                [
                    str(g.get("name")) if j == 0 else "",
                    Cell(name, "unit"),
                    Cell(format_value(c), "num"),
                    Cell(format_value(r), "num"),
                    Cell(f"[{format_value(c - r)}, {format_value(c + r)}]", "num"),
                ]
            )
    disturbance = raw.get("disturbance") or {}
    text = (
        table(["generator", "parameter", "centre", "radius", "interval"], rows)
        if rows
        else "<p>No generator: a single parameter point.</p>"
    )
    d_c = np.atleast_1d(np.asarray(disturbance.get("center", uset.disturbance.center), dtype=float))
    d_r = np.atleast_1d(np.asarray(disturbance.get("radius", uset.disturbance.radius), dtype=float))
    text += "<h3>Disturbance box [N·m]</h3>" + table(
        ["joint", "centre", "radius"],
        [
            [Cell(str(i + 1), "num"), Cell(format_value(c), "num"), Cell(format_value(r), "num")]
            for i, (c, r) in enumerate(zip(d_c, d_r))
        ],
    )
    return text


def _containment(checks: Sequence[tuple[Any, ...]]) -> str:
    if not checks:
        return "<p>No data file to check (the training files are not found here and none was given).</p>"
    rows = []
    for role, path, samples, report, _, _ in checks:
        fraction = float(report.get("contained_fraction", float("nan")))
        outside = int(np.sum(report.get("outside") or 0))
        pairs = int(samples.t.size) * int(np.size(report.get("outside") or [0]))
        rows.append(
            [
                role,
                Cell(path.name),
                Cell(str(int(samples.t.size)), "num"),
                Cell(format_fraction(fraction, pairs - outside, pairs), "num"),
                Cell(str(outside), "num"),
                Cell("pass", "pass") if outside == 0 else Cell("outside", "fail" if role == "training" else "info"),
            ]
        )
    legend = (
        '<p class="legend">Contained: the fraction of (sample, joint) pairs whose measured torque lies in the '
        "set's predicted interval (1e-9 of the largest |τ| of rounding). Reachset conformance asks this of the "
        "training data; on other data it is the validation (seed 001 §III-C).</p>"
    )
    return table(["data", "file", "samples", "contained", "outside (joint-samples)", "verdict"], rows) + legend


def _bands(checks: Sequence[tuple[Any, ...]], robot: Any) -> str:
    from .plots_identify import torque_interval_figure

    parts = []
    for role, path, samples, _, lower, upper in checks:
        parts.append(
            figure(
                torque_interval_figure(
                    samples.t, samples.tau, lower, upper, robot.joint_names, f"{robot.name}: {path.name} ({role})"
                ),
                f"{path.name} ({role}): measured torque in the set's predicted interval",
            )
        )
    return "".join(parts) or "<p>No data file.</p>"
