"""``robctl run`` and ``robctl validate``."""

from __future__ import annotations

import contextlib
import os
import sys
import time
from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import typer
from rich.console import Group
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

from ..errors import SpecError
from ..interrupts import sigterm_as_keyboard_interrupt
from ..metrics import Campaign, campaign_metrics
from ..paths import check_output_dir
from ..status import RunStatus
from ..units import joint_units_text
from .common import (
    EXIT_BAD_INPUT,
    EXIT_FAILED,
    EXIT_OK,
    MAX_MEMORY_OPT,
    MAX_STEPS_OPT,
    err_console,
    handles_errors,
    out_console,
    print_json,
    print_spec_error,
    print_warning,
    run_limits,
    styled,
    tagged,
    warn_shadowed_kinds,
)
from .identify import print_identification_step
from .render import format_value, summary_table
from .render_select import selection_table

if TYPE_CHECKING:
    from ..spec import LoadedSpec


class PlantChoice(str, Enum):
    random = "random"
    vertices = "vertices"
    grid = "grid"


SPEC_ARG = typer.Argument(..., help="experiment spec (YAML)", exists=True, dir_okay=False, readable=True)
SET_OPT = typer.Option(None, "--set", help="override KEY.PATH=VALUE (VALUE parsed as YAML); repeatable")


@handles_errors
def run(
    spec: Path = SPEC_ARG,
    set_: list[str] | None = SET_OPT,
    out: Path = typer.Option(Path("runs"), "--out", file_okay=False, help="output directory for run files"),
    json_: bool = typer.Option(False, "--json", help="print the summary as JSON on stdout"),
    samples: int | None = typer.Option(
        None, "--samples", min=1, help="campaign: number of true plants drawn from the uncertainty set"
    ),
    plants: PlantChoice | None = typer.Option(
        None, "--plants", help="campaign: how plants are drawn (random | vertices | grid)"
    ),
    sweep: list[str] | None = typer.Option(
        None,
        "--sweep",
        help="campaign: KEY.PATH=V1,V2,... (e.g. controller.kp=100,400); repeatable, "
        "settings are the cartesian product",
    ),
    workers: str = typer.Option(
        "1",
        "--workers",
        help="campaign: worker processes (Dask) or 'auto' (one per core when the "
        "campaign is long enough to pay for starting them). For a spec with identification.select "
        "and no --samples, --plants or --sweep: the workers that run each batch of its tests "
        "('auto': one per core, at most select.batch)",
    ),
    scheduler: str | None = typer.Option(
        None,
        "--scheduler",
        help="campaign: address of a Dask scheduler, tcp://host:port (with identification.select "
        "and no campaign option: its workers run the tests)",
    ),
    resume: Path | None = typer.Option(
        None,
        "--resume",
        file_okay=False,
        help="campaign: continue the campaign in this directory. For a spec with identification: and no "
        "--samples, --plants or --sweep: run it in this directory, taking the finished identification runs "
        "there (same resolved run spec) instead of running them again",
    ),
    max_memory: str | None = MAX_MEMORY_OPT,
    max_steps: str | None = MAX_STEPS_OPT,
) -> None:
    """Run an experiment: simulate, write one HDF5 file per controller, print the summary.

    With --samples, --plants, --sweep, --workers > 1, --scheduler or --resume
    it runs a campaign: every (plant, setting, controller) in a directory
    with campaign.json, then prints aggregate statistics. A spec with
    identification: is the exception: without --samples, --plants or
    --sweep it runs once; --workers and --scheduler say where the tests of
    identification.select run (in process, a local Dask cluster, a
    scheduler), and --resume DIR continues an interrupted identification
    step in DIR, taking its finished runs.
    """
    count = _workers(workers)
    # the first line, within the first second: before the imports (Pinocchio) and the robot load take seconds
    err_console.print(f"reading {spec} and loading its robot …", markup=False, highlight=False)
    from ..pipeline import run_spec
    from ..spec import load_spec

    loaded = load_spec(spec, set_ or [], run_limits(max_memory, max_steps))
    warn_shadowed_kinds(c.kind for c in loaded.spec.controller_list)
    check_output_dir(resume if resume is not None and resume.is_dir() else out)
    ident = loaded.spec.identification
    resuming = resume is not None and ident is not None and not (samples is not None or plants or sweep)
    if resuming:
        out = _resume_directory(resume)
    campaign_options = samples is not None or plants or sweep or (resume is not None and not resuming)
    selecting = ident is not None and ident.select is not None and not campaign_options
    if campaign_options or (not selecting and (count != 1 or scheduler)):
        raise typer.Exit(
            _campaign(
                loaded, out, json_, samples, plants.value if plants else None, sweep or [], count, scheduler, resume
            )
        )
    with contextlib.ExitStack() as stack:
        stack.enter_context(sigterm_as_keyboard_interrupt())
        bar = stack.enter_context(_ProgressBar())
        runner = None
        if selecting:  # the tests of identification.select run on the campaign executor (robctl.campaign)
            from ..campaign import task_runner

            runner = stack.enter_context(task_runner(select_workers(count, ident.select.batch), scheduler, out))
        outcome = run_spec(loaded, out_dir=out, progress=bar.update, run_tasks=runner, reuse=resuming)
    results, step = outcome.runs, outcome.identification  # step: robctl.pipeline.IdentificationOutcome
    if resuming:
        reused = len(step.reused) if step else 0
        err_console.print(f"resumed in {out}: {reused} finished identification run(s) taken, not run again")
    for warning in dict.fromkeys(w for r in results for w in r.warnings):  # the reference past the URDF limits
        print_warning(warning)
    not_run = [c.display_name for c in loaded.spec.controller_list[len(results) :]]
    if json_:
        print_json(
            {
                "spec": str(spec),
                **({"identification": identification_json(step)} if step else {}),
                "runs": [
                    {
                        "file": str(r.path) if r.path.exists() else None,
                        "controller": r.controller,
                        "kind": r.kind,
                        "status": r.status,
                        "reason": r.reason,
                        "summary": r.summary,
                    }
                    for r in results
                ],
                "not_run": not_run,
            }
        )
    else:
        if step is not None:
            print_identification_step(step.report, list(step.train_files), list(step.validation_files), step.set_path)
            if step.report.get("select"):
                out_console.print(selection_table(step.report["select"]))
        out_console.print(
            summary_table(
                [r.summary for r in results],
                [r.controller for r in results],
                title=f"{loaded.spec.name}",
                units=[r.constant_units for r in results],
                identified=step is not None,
                joint_names=next((r.joint_names for r in results if r.joint_names), ()),
            )
        )
    _report_files(results, not_run)
    failed = [r for r in results if r.status != RunStatus.OK]
    raise typer.Exit(EXIT_FAILED if failed or not_run else EXIT_OK)


def _report_files(results: list, not_run: list[str]) -> None:
    """One line per run on stderr (its file and status, or why it has none), and the controllers not run."""
    for r in results:
        if r.path.exists():
            err_console.print(f"wrote {r.path} ({r.status}{': ' + r.reason if r.reason else ''})")
        else:
            err_console.print(tagged("error:", r.reason))
    if not_run:
        why = "interrupted" if results[-1].status == RunStatus.INTERRUPTED else "stopped after the failed write"
        err_console.print(tagged(f"not run ({why}):", ", ".join(not_run), "yellow"))


def _resume_directory(resume: Path) -> Path:
    """The directory ``--resume`` names for an identification step: it must hold the step's run files."""
    if not resume.is_dir():
        raise SpecError(
            f"{resume} is not a directory: --resume continues the identification step whose run files are there",
            path="--resume",
        )
    return resume


def identification_json(step: Any) -> dict[str, Any]:
    """The ``identification`` entry of ``run --json`` (a `robctl.pipeline.IdentificationOutcome`).

    The files collected (``test_files``: the tests of ``identification.select``,
    in test order; ``reused_files``: those ``--resume`` took from finished
    runs instead of running them), the containment on training and validation data, the
    set's file, and the fit report (as ``robctl identify --json``; its
    ``select`` holds the test selection's block).
    """
    return {
        "train_files": [str(p) for p in step.train_files],
        "validation_files": [str(p) for p in step.validation_files],
        "test_files": [str(p) for p in step.test_files],
        "reused_files": [str(p) for p in step.reused],
        "training_containment": step.training_containment,
        "validation_containment": step.validation_containment,
        "set_file": str(step.set_path),
        "report": {**step.report, "file": str(step.set_path)},
    }


@handles_errors
def validate(
    spec: Path = SPEC_ARG,
    set_: list[str] | None = SET_OPT,
    max_memory: str | None = MAX_MEMORY_OPT,
    max_steps: str | None = MAX_STEPS_OPT,
    json_: bool = typer.Option(
        False, "--json", help="print the result as JSON on stdout (valid, errors, not_checked, robot, warnings)"
    ),
) -> None:
    """Check a spec (schema, files, robot, set, controller constants, size caps) without running it.

    Every independent stage's errors are reported at once: the schema of
    every section; then, once the robot loads, the uncertainty set and the
    trajectory each on its own; then the experiment and every controller.

    Prints what was read: the robot's joints and their types, locked joints,
    links merged into their parent body, torque and velocity limits, gravity
    and parameter count, and the run's samples. With --json the same as one
    JSON object on stdout (exit 2 when the spec is invalid, as without it).
    """
    from ..spec import load_spec

    try:
        loaded = load_spec(spec, set_ or [], run_limits(max_memory, max_steps))  # the schema: every key at once
    except SpecError as err:
        if not json_:
            raise
        print_json(
            {"spec": str(spec), "valid": False, "errors": err.errors, "not_checked": ["everything past the schema"]}
        )
        raise typer.Exit(EXIT_BAD_INPUT) from None
    warn_shadowed_kinds(c.kind for c in loaded.spec.controller_list)
    exp, problems, unchecked = check_stages(loaded)
    if problems:  # every independent stage's errors, then what could not be checked
        if json_:
            print_json({"spec": str(spec), "valid": False, "errors": problems, "not_checked": unchecked})
            raise typer.Exit(EXIT_BAD_INPUT)
        print_spec_error(SpecError(problems[0], errors=problems))
        for note in unchecked:
            err_console.print(tagged("not checked:", note, "yellow"))
        raise typer.Exit(EXIT_BAD_INPUT)
    if json_:
        print_json(validation_json(spec, loaded, exp))
        return
    robot = exp.robot
    err_console.print(
        tagged(
            "ok:",
            f"{spec} — robot {robot.name} ({robot.n} joint{'s' if robot.n != 1 else ''}), "
            f"{exp.n_samples} samples at {exp.dt:g} s × {exp.substeps} substep(s), "
            f"{len(loaded.spec.controller_list)} controller(s)",
            "green",
        )
    )
    err_console.print(
        f"  robot {robot.urdf_path}: {robot.n_params} parameters, gravity "
        f"{format_value(robot.model.gravity.linear)} m/s²"
    )
    for line in robot.readout.lines():  # joints and types, locked joints, merged links (robctl.robots)
        err_console.print(f"  {line}")
    effort, speed = joint_units_text("N·m", robot.joint_types), joint_units_text("rad/s", robot.joint_types)
    err_console.print(
        f"  torque limit {_limits_text(exp.torque_limit, effort, _limit_source(loaded, robot))}, "
        f"velocity limit {_limits_text(robot.velocity_limit, speed, 'URDF')}"
    )
    for warning in [*exp.limit_warnings, *space_warnings(loaded, exp)]:  # references past the URDF limits
        print_warning(warning)


def space_warnings(loaded: LoadedSpec, exp: Any) -> list[str]:
    """Points of ``identification.select.space`` whose reference leaves the URDF limits (corners and Sobol points)."""
    select = loaded.spec.identification.select if loaded.spec.identification is not None else None
    if select is None:
        return []
    from ..identification.space import build_space, space_limit_violations

    space = build_space(select.space, exp.robot.n, "identification.select.space")
    return [f"identification.select.space {line}" for line in space_limit_violations(space, exp.robot)]


def validation_json(spec: Path, loaded: LoadedSpec, exp: Any) -> dict[str, Any]:
    """``validate --json`` of a valid spec: what was read (robot, samples, limits, controllers) and the warnings."""
    robot = exp.robot

    def limits(values: Any) -> list[float | None]:
        return [float(v) if v is not None and float(v) > 0 and float(v) != float("inf") else None for v in values]

    return {
        "spec": str(spec),
        "valid": True,
        "errors": [],
        "not_checked": [],
        "robot": {
            "name": robot.name,
            "urdf": str(robot.urdf_path),
            "joints": list(robot.joint_names),
            "joint_types": list(robot.joint_types),
            "parameters": int(robot.n_params),
            "gravity_m_s2": [float(g) for g in robot.model.gravity.linear],
            "torque_limit": limits(exp.torque_limit) if exp.torque_limit is not None else [None] * robot.n,
            "velocity_limit": limits(robot.velocity_limit),
        },
        "samples": int(exp.n_samples),
        "dt_s": float(exp.dt),
        "substeps": int(exp.substeps),
        "controllers": [c.display_name for c in loaded.spec.controller_list],
        "warnings": [*exp.limit_warnings, *space_warnings(loaded, exp)],
    }


def check_stages(loaded: LoadedSpec) -> tuple[Any, list[str], list[str]]:
    """Build a validated spec's parts stage by stage, collecting every stage's errors (``validate``).

    The robot first (everything needs it); then the uncertainty set and the
    trajectory, each on its own, so an error in one does not hide the
    other's; then the experiment (plant, nominal, durations, limits) from
    them (`robctl.experiment.build_experiment` with these parts), every
    controller on its own, and the test space of ``identification.select``.

    Returns
    -------
    experiment : Experiment or None
        None when any stage failed.
    problems : list of str
        The rendered error lines (``file:line: key: message``), in stage order.
    unchecked : list of str
        The stages not built because one they need failed, in words.
    """
    from ..experiment import SharedParts, build_experiment
    from ..robots import load_robot
    from ..trajectories import build_trajectory
    from ..uncertainty import build_uncertainty

    spec, problems = loaded.spec, []

    def attempt(build: Any) -> Any:
        try:
            return build()
        except SpecError as err:
            problems.extend(loaded.locate(err).errors)
            return None

    robot = attempt(lambda: load_robot(spec.robot, loaded.base_dir))
    if robot is None:
        return None, problems, ["the uncertainty set, trajectory, plant and controllers (they need the robot)"]
    uset = attempt(lambda: build_uncertainty(spec.uncertainty, robot, loaded.base_dir))
    trajectory = attempt(lambda: build_trajectory(spec.trajectory, robot.n, loaded.base_dir))
    if uset is None or trajectory is None:
        return (
            None,
            problems,
            ["the plant, nominal model and controllers (they need the uncertainty set and the trajectory)"],
        )
    exp = attempt(lambda: build_experiment(loaded, shared=SharedParts(robot, uset, trajectory)))
    if exp is None:
        return None, problems, ["the controllers (they need the experiment)"]
    for i in range(len(spec.controller_list)):
        attempt(lambda i=i: exp.make_controller(i))
    if spec.identification is not None and spec.identification.select is not None:  # the test space's bounds
        from ..identification.active import build_space

        attempt(lambda: build_space(spec.identification.select.space, robot.n, "identification.select.space"))
    return (None if problems else exp), problems, []


def _limits_text(values: np.ndarray, unit: str, source: str) -> str:
    """``[150, 150, inf] N·m (sidecar)``, or ``none`` when no joint has a limit."""
    if not np.isfinite(values).any():
        return "none"
    return "[" + ", ".join(f"{v:g}" for v in values) + f"] {unit} ({source})"


def _limit_source(loaded: LoadedSpec, robot) -> str:
    """Where the torque limits came from: the spec, the sidecar or the URDF."""
    if loaded.spec.actuators.torque_limit is not None:
        return "actuators.torque_limit"
    return robot.torque_limit_source


class _ProgressBar:
    """A progress bar on stderr, shown only when stderr is a terminal and the run exceeds 1 s."""

    def __init__(self) -> None:
        self.enabled = sys.stderr.isatty()
        self.start = time.monotonic()
        self.progress: Progress | None = None
        self.tasks: dict[str, int] = {}

    def __enter__(self) -> _ProgressBar:
        return self

    def update(self, label: str, done: int, total: int) -> None:
        if not self.enabled or (self.progress is None and time.monotonic() - self.start < 1.0):
            return
        if self.progress is None:
            self.progress = Progress(
                TextColumn("{task.description}", markup=False),
                BarColumn(),
                TextColumn("{task.percentage:>3.0f}%"),
                TimeRemainingColumn(),
                console=err_console,
                transient=True,
            )
            self.progress.start()
        if label not in self.tasks:
            self.tasks[label] = self.progress.add_task(label, total=total)
        self.progress.update(self.tasks[label], completed=done)

    def __exit__(self, *exc: object) -> None:
        if self.progress is not None:
            self.progress.stop()


# -- campaigns ------------------------------------------------------------------------

MAX_ERRORS_SHOWN = 10


def _campaign(
    loaded: LoadedSpec,
    out: Path,
    json_: bool,
    samples: int | None,
    plants: str | None,
    sweep: list[str],
    workers: int | str,
    scheduler: str | None,
    resume: Path | None,
) -> int:
    """Plan, run and summarise a campaign; exit code 1 if a run failed, diverged or broke a guarantee.

    Also 1 when interrupted (Ctrl-C, SIGTERM): ``--resume DIR`` continues it.
    """
    from ..campaign import prepare_campaign, run_campaign

    plan = prepare_campaign(loaded, out, samples, plants, sweep, resume)
    for note in plan.notes:
        err_console.print(tagged("note:", note, "yellow"))
    where = f"scheduler {scheduler}" if scheduler else f"{workers} worker{'s' if workers != 1 else ''}"
    err_console.print(
        f"campaign {plan.directory}: {len(plan.plants)} plant(s) × {len(plan.settings)} "
        f"setting(s) → {len(plan.tasks)} runs on {where}"
    )
    with _ProgressBar() as bar:
        result = run_campaign(
            plan, workers, scheduler, resume is not None, lambda done, total, _r: bar.update("runs", done, total)
        )
    if json_:
        print_json(
            {
                "campaign": str(result.path),
                "ran": result.ran,
                "skipped": result.skipped,
                "interrupted": result.interrupted,
                "workers": result.workers,
                "aggregate": result.aggregate,
                "runs": result.records,
            }
        )
    else:
        out_console.print(
            campaign_table(
                result.aggregate,
                f"{loaded.spec.name}: {len(plan.tasks)} runs ({result.ran} run now, {result.skipped} resumed)",
            )
        )
    for warning in result.warnings:
        print_warning(warning)
    errors = [r for r in result.records if r["status"] == RunStatus.ERROR]
    for record in errors[:MAX_ERRORS_SHOWN]:
        err_console.print(
            tagged(
                f"run {record['index']} ({record['group']}, plant {record['plant']}) failed:", record["error"], "red"
            )
        )
    if len(errors) > MAX_ERRORS_SHOWN:
        err_console.print(f"... and {len(errors) - MAX_ERRORS_SHOWN} more failed runs (see {result.path})")
    err_console.print(f"wrote {result.path}")
    if result.interrupted:
        err_console.print(tagged("interrupted:", f"continue with --resume {plan.directory}", "yellow"))
    bad = any(r["failed"] or r["diverged"] or r["violated"] or r["pending"] for r in result.aggregate)
    return EXIT_FAILED if bad or result.interrupted else EXIT_OK


def _workers(text: str) -> int | str:
    """``--workers``: a positive integer or ``auto``."""
    if text.strip().lower() == "auto":
        return "auto"
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise SpecError(f"expected a positive integer or 'auto' (got {text!r})", path="--workers")
    return value


CAMPAIGN_METRICS = [(m.key, m.short_label, m.unit) for m in campaign_metrics(Campaign.TABLE)]
"""Metrics of the aggregate table, in order: the registry's `Campaign.TABLE` ones (``--json`` has every statistic)."""


def campaign_table(rows: list[dict], title: str) -> Group:
    """Aggregate statistics: run counts per group, then median / p95 / worst per metric and group.

    Groups are shown per controller (`robctl.report_campaign.grouped_by_controller`), its settings together.

    The best group per metric and statistic is in bold green (``*`` without colour).
    """
    from ..campaign import best_groups
    from ..report_campaign import grouped_by_controller
    from .compare import best_cell, best_marking

    rows = grouped_by_controller(rows)  # each controller's sweep settings together
    mark, legend = best_marking()
    counts = Table(title=title, title_justify="left")
    counts.add_column("controller (setting)")
    keys = ["runs", "ok", "diverged", "failed"]
    keys += ["violated"] if any(r["guaranteed"] for r in rows) else []
    keys += ["pending"] if any(r["pending"] for r in rows) else []
    headers = {"ok": "completed", "violated": "guarantee broken", "pending": "not run"}
    for key in keys:
        counts.add_column(headers.get(key, key), justify="right")
    for r in rows:
        counts.add_row(
            r["group"], *[styled(r[k], "red") if r[k] and k not in ("runs", "ok") else str(r[k]) for k in keys]
        )
    stats = Table(
        title=f"over the completed runs ({legend} per metric and column; p95 on the bad side)", title_justify="left"
    )
    for header, justify in (
        ("metric", "left"),
        ("unit", "left"),
        ("controller (setting)", "left"),
        ("median", "right"),
        ("p95", "right"),
        ("worst", "right"),
    ):
        stats.add_column(header, justify=justify, style="dim" if header == "unit" else None)
    for key, label, unit in CAMPAIGN_METRICS:
        present = [i for i, r in enumerate(rows) if key in r["stats"]]
        best = {stat: best_groups(rows, key, stat) for stat in ("median", "p95", "worst")}
        for j, i in enumerate(present):
            values = rows[i]["stats"][key]
            stats.add_row(
                label if j == 0 else "",
                unit if j == 0 else "",
                rows[i]["group"],
                *[best_cell(format_value(values[stat]), best[stat] == i, mark) for stat in ("median", "p95", "worst")],
                end_section=j == len(present) - 1,
            )
    return Group(counts, stats)


# -- identification.select ------------------------------------------------------------------------------------


def select_workers(requested: int | str, batch: int) -> int:
    """Worker processes for a ``select`` step: ``requested``, or for ``"auto"`` one per core up to ``batch``."""
    if requested != "auto":
        return int(requested)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return max(1, min(cores, batch))
