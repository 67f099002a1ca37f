"""``robctl identify``: guaranteed parameter bounds from measured data (seed 001 §III-C)."""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

import typer
from rich.table import Table
from rich.text import Text

from ..atomic import refuse_non_regular
from ..errors import SpecError
from ..interrupts import sigterm_as_keyboard_interrupt
from ..metrics import format_fraction
from ..units import display_unit
from .common import EXIT_FAILED, EXIT_OK, err_console, handles_errors, out_console, print_json, print_warning, styled
from .render import format_value

DATA_ARG = typer.Argument(
    ...,
    help="run files (.h5, uses /q_meas, /tau_meas), ROS 2 bag directories "
    "(sensor_msgs/msg/JointState, sqlite3 or MCAP) or CSV (columns t, "
    "q_<joint>, tau_<joint>, in any order)",
    exists=True,
    readable=True,
)

REPORT_KEYS = ("training", "validation", "mean_width", "disturbance", "warnings", "test_end", "generators")
"""The fit report's entries kept in the set file's provenance (``robctl report bounds.yaml`` shows them)."""


def _sigterm_as_interrupt(func: Any) -> Any:
    """``func`` with SIGTERM raising KeyboardInterrupt: `handles_errors` ends it as ``run`` (exit 1, not 143)."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with sigterm_as_keyboard_interrupt():
            return func(*args, **kwargs)

    return wrapper


@handles_errors
@_sigterm_as_interrupt
def identify(
    data: list[Path] = DATA_ARG,
    robot: str | None = typer.Option(None, "--robot", help="robot name or URDF (default: the run files')"),
    structure: str | None = typer.Option(
        None,
        "--structure",
        help="'box' (default: one generator per parameter), an uncertainty YAML "
        "(robctl identify output), a spec or an uncertainty section: its "
        "generators and bounds are the structure and the prior",
    ),
    norm: int = typer.Option(1, "--norm", help="1: summed width (LP); 2: summed squared width (QP)"),
    safety_factor: float = typer.Option(1.0, "--safety-factor", help="β ≥ 1: enlarge the fitted set"),
    validate: list[Path] | None = typer.Option(
        None, "--validate", exists=True, help="held-out data to check; repeatable"
    ),
    out: Path | None = typer.Option(
        None, "--out", dir_okay=False, help="write the set here (uncertainty YAML for `uncertainty: {from: …}`)"
    ),
    force: bool = typer.Option(False, "--force", help="overwrite --out if it exists"),
    check: Path | None = typer.Option(
        None,
        "--check",
        exists=True,
        dir_okay=False,
        help="only check this uncertainty YAML against DATA: which samples fall outside, by how much",
    ),
    cutoff: float = typer.Option(10.0, "--cutoff", help="zero-phase low-pass cut-off, Hz"),
    filter_: str = typer.Option("butterworth", "--filter", help="butterworth | savgol"),
    stride: int = typer.Option(1, "--stride", help="use every N-th sample"),
    test_end: int = typer.Option(4, "--test-end", help="rows of the test-end table (0: none)"),
    plot: Path | None = typer.Option(
        None,
        "--plot",
        dir_okay=False,
        help="PNG of measured torque in the predicted band (seed 001 Fig. 6), "
        "one per data file (FILE-<data file>.png when several)",
    ),
    topic: str = typer.Option("/joint_states", "--topic", help="ROS 2 bags: the JointState topic"),
    rate: float | None = typer.Option(
        None, "--rate", help="resample jittered stamps onto this rate, Hz (default: the median step's)"
    ),
    max_gap: float | None = typer.Option(
        None, "--max-gap", help="a longer step splits the data into segments, s (default: 3 nominal steps)"
    ),
    window: str | None = typer.Option(None, "--window", help="START:END, s: crop each file to this time"),
    drop_nonfinite: bool = typer.Option(
        False, "--drop-nonfinite", help="drop samples with NaN or Inf (a gap) instead of refusing the file"
    ),
    effort: str = typer.Option(
        "torque", "--effort", help="torque (N·m) | current (A, times --torque-per-amp or the sidecar's)"
    ),
    torque_per_amp: list[str] | None = typer.Option(
        None, "--torque-per-amp", help="JOINT=GAIN, signed N·m/A (K_T × gear ratio); repeatable"
    ),
    scheduler: str | None = typer.Option(
        None,
        "--scheduler",
        help="address of a Dask scheduler, tcp://host:port: run the violation checks of the fit there, chunk by chunk",
    ),
    json_: bool = typer.Option(False, "--json", help="print the report as JSON on stdout"),
) -> None:
    """Fit the tightest parameter and disturbance set that contains every measured torque.

    Reachset conformance (seed 001 §III-C, eq. (36)) solved globally: an LP
    (--norm 1) or QP (--norm 2) with HiGHS, by constraint generation.
    """

    import robctl.identification as ident

    options = _options(norm, safety_factor, cutoff, filter_, stride, test_end)
    ingest = _data_options(rate, max_gap, window, drop_nonfinite, effort, torque_per_amp)
    rob = ident.resolve_data_robot(data, robot)
    if check is not None:
        raise typer.Exit(_check(ident, check, data, rob, options, json_, topic, ingest))
    if out is not None and refuse_non_regular(out, "--out") and not force:  # a FIFO: refused even with --force
        raise SpecError(f"{out} exists (use --force to overwrite)", path="--out")
    result = ident.identify_files(
        data,
        rob,
        ident.load_structure(structure, rob),
        options,
        validate,
        topic=topic,
        data=ingest,
        scheduler=scheduler,
    )
    if out is not None:
        from ..identification.api import refuse_nonfinite_set

        refuse_nonfinite_set(result)
        result.uset.provenance["report"] = {key: result.report[key] for key in REPORT_KEYS if key in result.report}
        ident.write_uncertainty_yaml(result.uset, rob, out)
        result.report["file"] = str(out)
    if plot is not None:
        _plot(result, rob, plot)
    if json_:
        print_json(result.report)
    else:
        _print_report(result.report)
        _print_ingest(result.report.get("data", []))
    for line in result.report.get("notes", []):
        err_console.print(f"note: {line}", markup=False)
    for line in result.report["warnings"]:
        print_warning(line)
    if out is not None:
        err_console.print(f"wrote {out}")
    elif not json_:
        err_console.print("(no --out: the set was not written)")
    raise typer.Exit(EXIT_OK)


def _options(norm: int, beta: float, cutoff: float, method: str, stride: int, test_end: int) -> Any:
    from pydantic import ValidationError

    from ..identification import DerivativeFilter, FitOptions

    try:
        filt = DerivativeFilter(method=method, cutoff_hz=cutoff)
        return FitOptions(
            structure="box", norm=norm, safety_factor=beta, filter=filt, stride=stride, test_end_levels=test_end
        )
    except ValidationError as err:
        first = err.errors()[0]
        option = {
            "norm": "--norm",
            "safety_factor": "--safety-factor",
            "method": "--filter",
            "cutoff_hz": "--cutoff",
            "stride": "--stride",
            "test_end_levels": "--test-end",
        }
        raise SpecError(first["msg"], path=option.get(str(first["loc"][-1]), str(first["loc"][-1]))) from None


def _data_options(
    rate: float | None,
    max_gap: float | None,
    window: str | None,
    drop_nonfinite: bool,
    effort: str,
    torque_per_amp: list[str] | None,
) -> Any:
    """`robctl.identification.DataOptions` from the ingest options (errors name the option)."""
    from pydantic import ValidationError

    from ..identification import DataOptions

    span = None
    if window is not None:
        start, sep, end = window.partition(":")
        try:
            span = (float(start), float(end)) if sep else None
        except ValueError:
            span = None
        if span is None:
            raise SpecError(f"--window {window!r}: give START:END in seconds, e.g. 2.5:60", path="--window")
    gains = {}
    for item in torque_per_amp or []:
        joint, sep, value = item.partition("=")
        try:
            gains[joint.strip()] = float(value)
        except ValueError:
            sep = ""
        if not sep or not joint.strip():
            raise SpecError(
                f"--torque-per-amp {item!r}: give JOINT=GAIN (signed N·m/A), e.g. joint1=0.9", path="--torque-per-amp"
            )
    try:
        return DataOptions(
            rate_hz=rate,
            max_gap_s=max_gap,
            window=span,
            drop_nonfinite=drop_nonfinite,
            effort=effort,
            torque_per_amp=gains or None,
        )
    except ValidationError as err:
        first = err.errors()[0]
        option = {
            "rate_hz": "--rate",
            "max_gap_s": "--max-gap",
            "effort": "--effort",
            "torque_per_amp": "--torque-per-amp",
        }
        loc = [str(part) for part in first["loc"]]
        raise SpecError(first["msg"], path=next((option[p] for p in loc if p in option), "--window")) from None


def _check(
    ident: Any, check: Path, data: list[Path], rob: Any, options: Any, json_: bool, topic: str, ingest: Any
) -> int:
    from ..uncertainty import load_uncertainty_file

    uset = load_uncertainty_file(check, rob)
    samples = ident.prepare_samples(data, rob, options.filter, options.stride, topic, ingest)
    report = ident.check_conformance(uset, rob, samples)
    report["set"] = str(check)
    if json_:
        print_json(report)
    else:
        _print_check(report)
    return EXIT_OK if not any(report["outside"]) else EXIT_FAILED


def _plot(result: Any, rob: Any, path: Path) -> None:
    """The band plot of seed 001 Fig. 6 for every training data file (``--plot FILE.png``).

    One data file: ``FILE.png``. Several: one PNG each, ``FILE-<data file's
    stem>.png`` (with the file's position too, ``FILE-2-<stem>.png``, when
    two data files share a stem). Nothing is overwritten: when any name is
    taken, all get the next free suffix ``-1``, ``-2``… (`unique_pngs`).
    """
    from ..paths import safe_filename
    from ..plots import unique_pngs

    train, (lower, upper) = result.training, result.training_interval
    names = [Path(str(f["file"])).name for f in train.files]
    stems = [safe_filename(Path(n).stem) for n in names]
    if len(names) == 1:
        wanted = [path.stem]
    else:
        shared = {s for s in stems if stems.count(s) > 1}
        wanted = [f"{path.stem}-{k + 1}-{s}" if s in shared else f"{path.stem}-{s}" for k, s in enumerate(stems)]
    for k, (name, target) in enumerate(zip(names, unique_pngs(path.parent, wanted))):
        mine = train.segment == k  # Samples.segment: the index into files of each sample
        if mine.any():
            _plot_file(
                train.t[mine],
                [train.tau[mine], lower[mine], upper[mine]],
                rob,
                target,
                f"{rob.name}: measured torque in the identified interval\n{name}",
            )


def _plot_file(t: Any, series: list[Any], rob: Any, path: Path, title: str) -> None:
    """One data file's band plot; gaps between its segments (and their trimmed edges) stay blank."""
    import numpy as np

    from ..plots_identify import plot_torque_intervals

    steps = np.diff(t)
    cuts = np.flatnonzero(steps > 1.5 * np.median(steps)) + 1 if steps.size else np.array([], dtype=int)
    t = np.insert(t, cuts, np.nan)  # a gap between segments (and their trimmed edges) stays blank;
    series = [np.insert(a, cuts, a[cuts - 1], axis=0) for a in series]  # finite values there: not "outside"
    plot_torque_intervals(t, *series, rob.joint_names, path, title)
    err_console.print(f"wrote {path}")


def _interval(lo: float | None, hi: float | None) -> str:
    """``[lo, hi]``; None bounds (unbounded) print as ∓∞."""
    low = "−∞" if lo is None else format_value(float(lo))
    high = "+∞" if hi is None else format_value(float(hi))
    return f"[{low}, {high}]"


def print_identification_step(
    report: dict[str, Any], train_files: list[Path], validation_files: list[Path], set_file: Path
) -> None:
    """The fit report of a spec's ``identification:`` step (``robctl run``), on stdout.

    The files collected, the identified intervals against their priors, the
    containment on training and validation data, the test-end table and
    where the set was written. Takes plain values (an
    `robctl.identification.IdentifiedStep`'s fields), so any caller that has them can print it.
    """
    files = Table(title="identification: data collected", title_justify="left")
    files.add_column("role")
    files.add_column("run file", overflow="fold")
    for role, paths in (("training", train_files), ("validation", validation_files)):
        for path in paths:
            files.add_row(role, str(path))
    out_console.print(files)
    _print_report(report)
    if not report.get("test_end"):
        out_console.print("test-end table: not computed (set identification.fit.test_end_levels, e.g. 4)")
    train, valid = report["training"], report.get("validation")
    out_console.print(
        "containment of the identified set (sample-joint pairs): training "
        + _pairs_inside(train)
        + (f", validation {_pairs_inside(valid)}" if valid else ", no validation data")
    )
    out_console.print(f"identified set written to {set_file} (the controllers below run with it)")
    for line in report.get("warnings", []):
        print_warning(line)


def _print_report(report: dict[str, Any]) -> None:
    solver = report["solver"]
    out_console.print(
        styled(report["robot"], "bold")
        + Text(
            f": {report['samples']} samples × {len(report['joints'])} joints, "
            f"{report['structure']}, norm {report['norm']}, β = {format_value(report['safety_factor'])}\n"
            f"{solver['name']} {solver['status']} ({solver['method']}: {solver['rounds']} rounds, "
            f"{solver['rows']} of {solver['total_rows']} rows, {solver['time_s']:.2f} s); "
            f"objective {format_value(report['objective'])}"
        )
    )
    table = Table(title="parameters: identified vs prior", title_justify="left")
    for column in ("generator", "unit", "identified", "prior"):
        table.add_column(column, justify="left" if column != "identified" else "right")
    for row in report["generators"]:
        if row["excited"]:
            table.add_row(
                row["parameter"],
                row["unit"],
                _interval(row["lower"], row["upper"]),
                _interval(row["prior_lower"], row["prior_upper"]),
            )
    skipped = sum(not row["excited"] for row in report["generators"])
    if skipped:
        table.caption = f"{skipped} generator(s) not excited by the data (not shown)"
    out_console.print(table)
    out_console.print(_joint_table(report))
    if report.get("test_end"):
        out_console.print(_test_end_table(report))


def _pairs_inside(check: dict[str, Any]) -> str:
    """``inside/all (p%)`` of a containment (``samples``, per-joint ``outside``), `format_fraction`'s format."""
    pairs = int(check["samples"]) * len(check["outside"])
    return format_fraction(check["contained_fraction"], pairs - int(sum(check["outside"])), pairs)


def _joint_table(report: dict[str, Any]) -> Table:
    table = Table(title="per joint", title_justify="left")
    joint_units = [display_unit(u) for u in report.get("effort_units") or []]  # N at a prismatic joint
    unit = ", ".join(dict.fromkeys(joint_units)) or "N·m"
    for column in (
        "joint",
        f"disturbance d, {unit}",
        "prior",
        f"mean width, {unit}",
        "training inside",
        "validation inside",
    ):
        table.add_column(column, justify="right" if column != "joint" else "left")
    train, valid = report["training"], report.get("validation")
    for i, row in enumerate(report["disturbance"]):
        v = "—" if not valid else f"{valid['samples'] - valid['outside'][i]}/{valid['samples']}"
        joint = row["joint"] + (f" [{joint_units[i]}]" if len(set(joint_units)) > 1 else "")
        table.add_row(
            joint,
            _interval(row["lower"], row["upper"]),
            _interval(row["prior_lower"], row["prior_upper"]),
            format_value(report["mean_width"][i]),
            f"{train['samples'] - train['outside'][i]}/{train['samples']}",
            v,
        )
    table.caption = f"sample-joint pairs inside: training {_pairs_inside(train)}" + (
        f", validation {_pairs_inside(valid)}" if valid else ""
    )
    return table


def _test_end_table(report: dict[str, Any]) -> Table:
    table = Table(title="test-end criterion (seed 001 §IV): fit on the first L samples", title_justify="left")
    unit = ", ".join(dict.fromkeys(display_unit(u) for u in report.get("effort_units") or [])) or "N·m"
    for column in ("L", f"mean width per joint, {unit}", f"Σ d_r, {unit}", "all samples inside"):
        table.add_column(column, justify="right")
    for row in report["test_end"]:
        table.add_row(
            str(row["samples"]),
            format_value(row["mean_width"]),
            format_value(row["disturbance_radius_sum"]),
            format_fraction(row["contained_fraction_all"]),
        )
    return table


def _print_ingest(files: list[dict[str, Any]]) -> None:
    """What ingest did per file: stamps (median, p99, max step), segments, dropped and skipped samples."""
    if not files:
        return
    table = Table(title="data: stamps and segments", title_justify="left")
    for column in (
        "file",
        "samples",
        "step median / p99 / max, ms",
        "segments",
        "resampled",
        "duplicates",
        "non-finite dropped",
        "messages skipped",
    ):
        table.add_column(column, justify="left" if column == "file" else "right", overflow="fold")
    for row in files:
        stamps = row.get("stamps", {})
        steps = " / ".join(
            f"{1e3 * stamps[k]:.3g}" for k in ("median_step_s", "p99_step_s", "max_step_s") if k in stamps
        )
        table.add_row(
            Path(row["file"]).name,
            str(row["samples"]),
            steps,
            str(len(row.get("segments", []))),
            str(stamps.get("resampled_segments", 0)),
            str(row.get("duplicates", 0)),
            str(row.get("dropped_nonfinite", 0)),
            str(row.get("skipped_messages", 0)),
        )
    out_console.print(table)
    several = [row for row in files if len(row.get("segments", [])) > 1]
    if several:
        segments = Table(title="segments (split at gaps; each filtered and trimmed on its own)", title_justify="left")
        for column in ("file", "start, s", "end, s", "samples", "resampled"):
            segments.add_column(column, justify="left" if column == "file" else "right")
        for row in several:
            for seg in row["segments"]:
                segments.add_row(
                    Path(row["file"]).name,
                    f"{seg['start_s']:.6g}",
                    f"{seg['end_s']:.6g}",
                    str(seg["samples"]),
                    "yes" if seg["resampled"] else "no",
                )
        out_console.print(segments)


def _print_check(report: dict[str, Any]) -> None:
    table = Table(title=f"conformance of {report['set']} on {report['samples']} samples", title_justify="left")
    for column in ("joint", "outside", "max excess, N·m", "mean width, N·m"):
        table.add_column(column, justify="right" if column != "joint" else "left")
    for i, joint in enumerate(report["joints"]):
        table.add_row(
            joint,
            str(report["outside"][i]),
            format_value(report["max_excess"][i]),
            format_value(report["mean_width"][i]),
        )
    table.caption = f"sample-joint pairs inside: {_pairs_inside(report)}"
    out_console.print(table)
    if report["worst"]:
        worst = Table(title="worst samples", title_justify="left")
        for column in ("file", "t, s", "joint", "τ", "interval", "excess"):
            worst.add_column(column)
        for row in report["worst"]:
            worst.add_row(
                Path(row["file"]).name,
                format_value(row["t"]),
                row["joint"],
                format_value(row["tau"]),
                _interval(row["lower"], row["upper"]),
                format_value(row["excess"]),
            )
        out_console.print(worst)
