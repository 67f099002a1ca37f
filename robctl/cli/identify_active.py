"""``robctl identify propose`` and ``robctl identify status``: active identification on a real robot.

Source: seeds/001_061f90cfaac33ab3.txt (Giusti, Liu, Althoff), §IV, before
Fig. 6: "choose test cases that bring the most probable improvements using
Bayesian optimization. The resulting Gaussian process model is then also
used as a test end criterion by defining a lower threshold for the
probability of a failing test case". robctl cannot run a test on the user's
robot, so the loop of `robctl.identification.active.select_tests` is cut at the
robot: ``propose`` replays the loop on the logs so far (`gather`: which
tests join the fit, the current set, every test's objective), asks
`robctl.identification.active.choose_tests` for the next test and writes it
(``next.yaml``: a trajectory spec and a ``test:`` block; ``next.csv``: the
reference q, q̇, q̈ at the robot's rate); the user runs it and calls
``propose`` again with ``--test next.yaml=LOG``. ``status`` prints the tests
and the Gaussian process's probability of a failing test (the stop rule).

``robctl identify`` stays the fit (`robctl.cli.identify.identify`):
`DefaultCommandGroup` sends any first argument that is not ``propose``,
``status`` or ``fit`` to the fit, so ``robctl identify DATA... [options]``
works as before.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import typer
from rich.text import Text

from ..errors import SpecError
from .common import EXIT_OK, FlagCommand, FlagGroup, err_console, handles_errors, out_console, print_json, print_warning
from .identify import _data_options, _options, _sigterm_as_interrupt
from .identify import identify as fit_command
from .identify_proposals import RobotTest, load_select_options, parse_test_option, read_tests
from .render import format_value
from .render_select import selection_table, stop_line

DEFAULT_COMMAND = "fit"
"""The subcommand ``robctl identify ARG...`` runs when ARG is not a subcommand's name."""


class DefaultCommandGroup(FlagGroup):
    """A group that runs `DEFAULT_COMMAND` when the first argument is not one of its commands.

    ``robctl identify DATA... [options]`` is ``robctl identify fit DATA...``;
    ``robctl identify propose ...`` and ``status ...`` are the subcommands.
    A data file named like a subcommand is given as ``./propose``. With no
    argument the fit runs (and says that DATA is missing, exit 2, as before
    the group). ``--help`` shows the subcommands, then the fit's help.
    """

    def parse_args(self, ctx: Any, args: list[str]) -> list[str]:
        help_names = set(self.get_help_option_names(ctx))
        if not args or (args[0] not in self.commands and args[0] not in help_names):
            args = [DEFAULT_COMMAND, *args]
        return super().parse_args(ctx, args)

    def format_help(self, ctx: Any, formatter: Any) -> None:
        super().format_help(ctx, formatter)
        command = self.commands[DEFAULT_COMMAND]
        with command.make_context(DEFAULT_COMMAND, ["--help"], parent=ctx, resilient_parsing=True) as sub:
            command.format_help(sub, formatter)


@dataclass
class State:
    """What both subcommands compute: the robot, the space, the tests replayed, the current set."""

    robot: Any
    options: Any
    space: Any
    space_sha: str
    tests: list[RobotTest]
    result: Any  # IdentificationResult of the current training set, or None (no data yet)
    objectives: Any  # (k,) each test's objective against `result`'s set
    when_run: list[float | None]  # each test's objective against the set fitted before it (None: no set yet)
    added: list[bool]  # whether each test's data are in the training set
    rate_hz: float | None


def gather(
    data: list[Path] | None,
    space_file: Path,
    test_items: list[str] | None,
    robot_ref: str | None,
    structure: str | None,
    fit_options: Any,
    ingest: Any,
    topic: str,
) -> State:
    """Read SPACE.yaml and the tests, then replay the loop of `robctl.identification.active.select_tests` on the logs.

    The recorded tests are told, in index order and in the rounds the loop
    ran them (the first ``initial``, then rounds of ``batch``), to a
    `robctl.identification.active.TestSelection`, so the rule is the loop's own:
    DATA and the first ``initial`` (space-filling) tests are fitted; each
    later test is checked against the set fitted before its round, and a
    test that violates it (objective > 0) joins the training data (and any
    earlier test a refit leaves outside). The tests that held stay out of the
    fit, so their objectives against the current set are those of held-out
    tests — what the Gaussian process learns from.

    Parameters
    ----------
    data : list of Path or None
        Baseline logs (always fitted).
    space_file : Path
        SPACE.yaml (`load_select_options`).
    test_items : list of str or None
        The ``--test PROPOSAL=LOG`` values.
    robot_ref : str or None
        ``--robot`` (default: the first run file's robot).
    structure : str or None
        ``--structure`` (`robctl.identification.load_structure`).
    fit_options, ingest : FitOptions, DataOptions
        How the logs are fitted and read.
    topic : str
        ROS 2 bags' JointState topic.

    Returns
    -------
    State
        ``rate_hz`` (Hz) is ``ingest.rate_hz`` or the logs' median rate (None without logs).

    Raises
    ------
    SpecError
        A bad SPACE.yaml, proposal or log (naming the file), a log given twice, no robot.
    """

    import numpy as np

    import robctl.identification as ident

    from ..identification.active import Choice, TestSelection

    data = list(data or [])
    logs_given = data + [parse_test_option(item)[1] for item in test_items or []]
    if not logs_given and robot_ref is None:
        raise SpecError("give the robot: --robot NAME|URDF (no data yet)", path="--robot")
    robot = ident.resolve_data_robot(logs_given, robot_ref)
    options, space, space_sha = load_select_options(space_file, robot)
    tests = read_tests(list(test_items or []), space, space_sha)
    structure_ = ident.load_structure(structure, robot) if data or tests else None

    def prepare(paths: list[Path]) -> Any:
        return ident.prepare_samples(paths, robot, fit_options.filter, fit_options.stride, topic, ingest)

    def fit(training: Any) -> Any:
        return ident.identify(robot, training, structure_, fit_options)

    base = [prepare(data)] if data else []
    samples = [prepare([test.log]) for test in tests]
    seen: dict[str, Path] = {}
    for part in base + samples:  # a log given twice would count twice
        for row in part.files:
            if row["sha256"] in seen:
                raise SpecError(f"{row['file']}: the same data as {seen[row['sha256']]}", path="--test")
            seen[row["sha256"]] = Path(row["file"])
    selection = TestSelection(space, options, fit, robot, base)
    first = min(options.initial, len(tests))
    groups = [range(0, first)] + [
        range(start, min(start + options.batch, len(tests))) for start in range(first, len(tests), options.batch)
    ]
    for group in (g for g in groups if len(g)):  # the rounds as the loop ran them: initial, then batches
        points = np.array([tests[i].x for i in group])
        chances = [tests[i].probability for i in group]
        origin = tests[group[0]].origin
        probabilities = (
            None if all(c is None for c in chances) else np.array([np.nan if c is None else c for c in chances])
        )
        selection.tell(Choice(points, origin, None, probabilities), [samples[i] for i in group])
    records = selection.tests
    objectives = np.array(selection.objectives) if records else np.empty(0)
    when_run = [rec.objective_when_run for rec in records]
    added = [rec.added for rec in records]
    result = selection.result
    rate = ingest.rate_hz
    if rate is None:
        steps = [row["stamps"]["median_step_s"] for part in base + samples for row in part.files]
        rate = float(1.0 / np.median(steps)) if steps else None
    return State(robot, options, space, space_sha, tests, result, objectives, when_run, added, rate)


def choose(state: State, count: int) -> Any:
    """`robctl.identification.active.choose_tests` on the tests so far: the next ``count`` points and the GP's view."""
    import numpy as np

    from ..identification.active import choose_tests

    X = np.array([test.x for test in state.tests]).reshape(len(state.tests), state.space.d)
    return choose_tests(state.space, state.options, X, np.asarray(state.objectives, dtype=float), count)


def status_report(state: State, assessment: Any, when_run: list[float | None] | None = None) -> dict[str, Any]:
    """The tests and the stop rule as JSON-ready data (the fields of `SelectionResult.report`)."""
    from ..identification.active import settings_block

    opts = state.options
    tests = []
    for i, test in enumerate(state.tests):
        row = {
            "index": test.index,
            "origin": test.origin,
            "parameters": state.space.parameters(test.x),
            "objective": float(state.objectives[i]),
            "proposal": str(test.proposal),
            "file": str(test.log),
            "probability_when_chosen": test.probability,
        }
        if when_run is not None:
            row["objective_when_run"] = when_run[i]
            row["violated"] = None if when_run[i] is None else bool(when_run[i] > 0)
            row["added"] = bool(state.added[i])
        tests.append(row)
    stop: dict[str, Any] = {"holds": False, "reason": None, "tests": len(tests)}
    if assessment is not None:
        stop.update(
            holds=bool(assessment.stop),
            reason="probability" if assessment.stop else None,
            max_probability=float(assessment.max_probability),
            mean_probability=float(assessment.mean_probability),
            argmax=state.space.parameters(assessment.argmax),
        )
    if not stop["holds"] and len(tests) >= opts.budget:
        stop.update(holds=True, reason="budget")
    return {
        **settings_block(opts, state.space),
        "robot": state.robot.name,
        "space_sha256": state.space_sha,
        "tests": tests,
        "first_violation": next((row["index"] + 1 for row in tests if row.get("violated")), None),
        "stop": stop,
    }


def proposal_paths(out: Path, count: int, numbered: bool) -> list[tuple[Path, Path]]:
    """(YAML, CSV) of each proposal: ``out`` and ``out``'s .csv, or (``numbered``, batch > 1) ``<stem>-1.yaml`` …"""
    stems = [f"{out.stem}-{k + 1}" for k in range(count)] if numbered else [out.stem][:count]
    suffix = out.suffix or ".yaml"
    return [(out.with_name(stem + suffix), out.with_name(stem + ".csv")) for stem in stems]


def reference_csv(trajectory: Any, joints: list[str], rate_hz: float) -> tuple[str, Any, Any]:
    """The reference t, q, q̇, q̈ of ``trajectory`` (a `TrajectorySpec`) at ``rate_hz``: (CSV text, t, `Reference`).

    t_k = k / rate_hz for k = 0 … ⌊duration · rate_hz⌋, s; q rad, q̇ rad/s,
    q̈ rad/s² (m, m/s, m/s² at a prismatic joint), each printed with 17
    significant digits (read back bit for bit).
    """
    import numpy as np

    from ..trajectories import build_trajectory

    traj = build_trajectory(trajectory, len(joints))
    count = int(np.floor(traj.duration * rate_hz + 1e-9)) + 1
    t = np.arange(count) / rate_hz
    ref = traj.evaluate(t)
    header = ["t", *[f"{kind}_{joint}" for kind in ("q", "dq", "ddq") for joint in joints]]
    table = np.column_stack([t, ref.q, ref.dq, ref.ddq])
    lines = [",".join(header)] + [",".join(f"{value:.17g}" for value in row) for row in table]
    return "\n".join(lines) + "\n", t, ref


def proposal_document(
    state: State, x: Any, index: int, origin: str, probability: float | None, space_file: Path, csv: Path
) -> tuple[dict[str, Any], Any]:
    """next.yaml's data (``trajectory:`` and ``test:``) and the validated `TrajectorySpec` of the test at ``x``."""
    from pydantic import TypeAdapter

    from ..trajectories import TrajectorySpec

    trajectory = state.space.trajectory(x)
    spec = TypeAdapter(TrajectorySpec).validate_python(trajectory)
    document = {
        "trajectory": _plain(trajectory),
        "test": {
            "index": int(index),
            "parameters": {name: float(value) for name, value in state.space.parameters(x).items()},
            "origin": origin,
            "probability": None if probability is None else float(probability),
            "space": str(space_file),
            "space_sha256": state.space_sha,
            "robot": state.robot.name,
            "rate_hz": float(state.rate_hz),
            "csv": csv.name,
            "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        },
    }
    return document, spec


def _plain(value: Any) -> Any:
    """Numpy scalars and arrays in a trajectory mapping as plain floats and lists (YAML-ready)."""
    from ..plain import to_plain

    return to_plain(value)


OPTIONAL_DATA_ARG = typer.Argument(
    None,
    help="baseline logs fitted with the tests' (formats as robctl identify: run files, bags, CSV); "
    "none before the first test",
    exists=True,
    readable=True,
)
SPACE_OPT = typer.Option(
    ...,
    "--space",
    exists=True,
    dir_okay=False,
    help="the test space: a mapping as a spec's identification.select "
    "(space: {trajectory: ..., bounds: ...}, kind, budget, initial, batch, stop_probability, seed)",
)
TEST_OPT = typer.Option(
    None,
    "--test",
    metavar="PROPOSAL=LOG",
    help="an earlier proposal (next.yaml) and the log recorded when it ran on the robot; repeatable",
)
ROBOT_OPT = typer.Option(None, "--robot", help="robot name or URDF (default: the run files')")
STRUCTURE_OPT = typer.Option(
    None, "--structure", help="'box' (default), an uncertainty YAML or a spec: the structure and prior (as identify)"
)
RATE_OPT = typer.Option(
    None,
    "--rate",
    help="the robot's rate, Hz: the logs are resampled onto it and next.csv written at it (default: the logs' median)",
)
MAX_GAP_OPT = typer.Option(None, "--max-gap", help="a longer step splits a log into segments, s")
DROP_OPT = typer.Option(False, "--drop-nonfinite", help="drop samples with NaN or Inf (a gap) instead of refusing")
EFFORT_OPT = typer.Option("torque", "--effort", help="torque (N·m) | current (A, times --torque-per-amp)")
GAIN_OPT = typer.Option(None, "--torque-per-amp", help="JOINT=GAIN, signed N·m/A; repeatable")
CUTOFF_OPT = typer.Option(10.0, "--cutoff", help="zero-phase low-pass cut-off, Hz")
FILTER_OPT = typer.Option("butterworth", "--filter", help="butterworth | savgol")
NORM_OPT = typer.Option(1, "--norm", help="1: summed width (LP); 2: summed squared width (QP)")
BETA_OPT = typer.Option(1.0, "--safety-factor", help="β ≥ 1: enlarge the fitted set (the tests are checked against it)")
TOPIC_OPT = typer.Option("/joint_states", "--topic", help="ROS 2 bags: the JointState topic")
JSON_OPT = typer.Option(False, "--json", help="print the report as JSON on stdout")


def _setup(
    data: list[Path] | None,
    space: Path,
    test: list[str] | None,
    robot: str | None,
    structure: str | None,
    norm: int,
    safety_factor: float,
    cutoff: float,
    filter_: str,
    rate: float | None,
    max_gap: float | None,
    drop_nonfinite: bool,
    effort: str,
    torque_per_amp: list[str] | None,
    topic: str,
) -> tuple[State, Any, Any]:
    fit_options = _options(norm, safety_factor, cutoff, filter_, 1, 0)
    ingest = _data_options(rate, max_gap, None, drop_nonfinite, effort, torque_per_amp)
    return gather(data, space, test, robot, structure, fit_options, ingest, topic), fit_options, ingest


@handles_errors
@_sigterm_as_interrupt
def propose(
    data: list[Path] | None = OPTIONAL_DATA_ARG,
    space: Path = SPACE_OPT,
    out: Path = typer.Option(
        ...,
        "--out",
        dir_okay=False,
        help="the proposal (trajectory spec + test block); its reference next.csv beside it "
        "(batch b > 1: OUT-1.yaml … OUT-b.yaml and their CSVs)",
    ),
    test: list[str] | None = TEST_OPT,
    force: bool = typer.Option(False, "--force", help="overwrite the proposal files if they exist"),
    robot: str | None = ROBOT_OPT,
    structure: str | None = STRUCTURE_OPT,
    norm: int = NORM_OPT,
    safety_factor: float = BETA_OPT,
    cutoff: float = CUTOFF_OPT,
    filter_: str = FILTER_OPT,
    rate: float | None = RATE_OPT,
    max_gap: float | None = MAX_GAP_OPT,
    drop_nonfinite: bool = DROP_OPT,
    effort: str = EFFORT_OPT,
    torque_per_amp: list[str] | None = GAIN_OPT,
    topic: str = TOPIC_OPT,
    json_: bool = JSON_OPT,
) -> None:
    """Propose the next test(s) to run on the robot, from the data and the tests run so far.

    Replays the loop of a spec's identification.select on DATA and the --test
    logs (DATA and the first `initial` tests are fitted; a later test joins
    the fit when it violated the set fitted before it), computes each test's
    falsification objective against the current set and chooses the next
    test: the next scrambled-Sobol point for the first `initial` tests, then
    the maximum of the Gaussian process's probability of a violation (seed
    001 §IV), or a uniform draw (kind: random). Writes OUT (a trajectory
    spec, usable as a spec's trajectory:, and a test: block) and OUT's .csv
    (t, q_<joint>, dq_<joint>, ddq_<joint> at the robot's rate). Run it, then
    call propose again with --test OUT=LOG. docs/active_identification.md
    walks through it.
    """
    from ..atomic import atomic_write_text, check_output_file, refuse_non_regular
    from ..yamlio import dump_yaml

    if refuse_non_regular(out, "--out") and not force:  # before the fit; each file is checked again below
        raise SpecError(f"{out} exists (use --force to overwrite)", path="--out")
    state, _, _ = _setup(
        data,
        space,
        test,
        robot,
        structure,
        norm,
        safety_factor,
        cutoff,
        filter_,
        rate,
        max_gap,
        drop_nonfinite,
        effort,
        torque_per_amp,
        topic,
    )
    if state.rate_hz is None:
        raise SpecError("give the robot's rate: --rate HZ (no logs yet to take it from)", path="--rate")
    opts = state.options
    count = max(0, min(opts.batch, opts.budget - len(state.tests)))
    paths = proposal_paths(out, count, numbered=opts.batch > 1)
    for yaml_path, csv_path in paths:
        check_output_file(yaml_path, "--out", force)
        check_output_file(csv_path, "--out", force)
    choice = choose(state, count)
    points, origin, assessment = choice.points, choice.origin, choice.assessment
    probabilities = [None] * len(points) if choice.probabilities is None else [float(p) for p in choice.probabilities]
    first = max((t.index for t in state.tests), default=-1) + 1
    if origin == "sobol":  # the Sobol points after the last index (= choose_tests' when no test was left out)
        points = state.space.sobol(count, opts.seed, skip=first)
    written, limits = [], []
    for k, ((yaml_path, csv_path), x) in enumerate(zip(paths, points)):
        document, spec = proposal_document(state, x, first + k, origin, probabilities[k], space, csv_path)
        text, t, ref = reference_csv(spec, list(state.robot.joint_names), state.rate_hz)
        limits.extend(f"test {first + k}: {hit}" for hit in _limit_messages(state.robot, t, ref))
        atomic_write_text(csv_path, text, "reference")
        header = (
            f"# robctl identify propose: test {first + k} of {space.name} ({origin}); run {csv_path.name} "
            f"on the robot, then: robctl identify propose ... --test {yaml_path.name}=LOG\n"
        )
        atomic_write_text(yaml_path, header + dump_yaml(document), "proposal")
        written.append({**document["test"], "file": str(yaml_path), "csv": str(csv_path)})
    report = status_report(state, assessment, state.when_run)
    report["proposals"] = written
    if json_:
        print_json(report)
    elif report["tests"]:  # no empty table before the first test
        out_console.print(_tests_table(report))
    for row in written:
        chance = "" if row["probability"] is None else f", P(violation) {format_value(row['probability'])}"
        values = ", ".join(f"{name} = {format_value(v)}" for name, v in row["parameters"].items())
        err_console.print(f"test {row['index']} ({row['origin']}{chance}): {values}", markup=False)
        err_console.print(f"wrote {row['file']} and {row['csv']} ({format_value(row['rate_hz'])} Hz)", markup=False)
    for line in limits:
        print_warning(line)
    _notes(report, safety_factor)
    if not written:
        err_console.print(
            f"note: the budget of {opts.budget} tests is spent: nothing proposed (raise budget in {space} to go on)",
            markup=False,
        )
    raise typer.Exit(EXIT_OK)


def _tests_table(report: dict[str, Any]) -> Any:
    """The tests and the stop line, as ``robctl run`` prints a spec's (`robctl.cli.render_select`)."""
    return selection_table(report, f"tests of the space ({report['kind']}, {report['robot']})")


def _limit_messages(robot: Any, t: Any, ref: Any) -> list[str]:
    """Where a proposal's reference leaves the URDF's position or velocity limits (`robctl.reference_limits`)."""
    from ..reference_limits import reference_limit_violations

    hits = reference_limit_violations(
        robot.joint_names, robot.joint_types, t, ref.q, ref.dq, robot.position_limit, robot.velocity_limit
    )
    return [hit.message() for hit in hits]


def _notes(report: dict[str, Any], safety_factor: float) -> None:
    """The stop rule's verdict and, with β = 1, why it can hardly fire (on stderr)."""
    if report["stop"]["holds"]:
        err_console.print(f"note: {stop_line(report)}", markup=False)
    if safety_factor == 1.0 and report["tests"]:
        err_console.print(
            "note: safety factor β = 1: the fitted set touches its training tests, so P(violation) stays near 1/2 "
            "beside them and the stop rule can hardly fire; give --safety-factor > 1 (seed 001 §IV-D), e.g. 1.2",
            markup=False,
        )


@handles_errors
@_sigterm_as_interrupt
def status(
    data: list[Path] | None = OPTIONAL_DATA_ARG,
    space: Path = SPACE_OPT,
    test: list[str] | None = TEST_OPT,
    robot: str | None = ROBOT_OPT,
    structure: str | None = STRUCTURE_OPT,
    norm: int = NORM_OPT,
    safety_factor: float = BETA_OPT,
    cutoff: float = CUTOFF_OPT,
    filter_: str = FILTER_OPT,
    rate: float | None = RATE_OPT,
    max_gap: float | None = MAX_GAP_OPT,
    drop_nonfinite: bool = DROP_OPT,
    effort: str = EFFORT_OPT,
    torque_per_amp: list[str] | None = GAIN_OPT,
    topic: str = TOPIC_OPT,
    json_: bool = JSON_OPT,
) -> None:
    """The tests run so far, the probability of a failing test and whether to stop testing.

    The same replay as propose: each test's objective against the current
    set and against the set fitted before it ("when run"; violated when > 0,
    and then its data joined the fit); the Gaussian process's max and mean
    probability of a violation over the space, and the stop rule (max <
    stop_probability, or the budget spent). Exit 0 whatever it says.
    """
    state, _, _ = _setup(
        data,
        space,
        test,
        robot,
        structure,
        norm,
        safety_factor,
        cutoff,
        filter_,
        rate,
        max_gap,
        drop_nonfinite,
        effort,
        torque_per_amp,
        topic,
    )
    assessment = choose(state, 0).assessment
    report = status_report(state, assessment, state.when_run)
    if json_:
        print_json(report)
    else:
        out_console.print(_tests_table(report) if report["tests"] else Text(stop_line(report)))
    if safety_factor == 1.0 and report["tests"]:
        _notes({**report, "stop": {"holds": False}}, safety_factor)
    raise typer.Exit(EXIT_OK)


app = typer.Typer(
    name="identify",
    cls=DefaultCommandGroup,
    help="Fit guaranteed parameter bounds to measured data (the default command: robctl identify DATA... "
    "runs the fit, whose options are below), or, for a real robot, propose the next identification test and "
    "report the probability of a failing one. A data file named propose or status is given as ./propose.",
    add_completion=False,
    pretty_exceptions_enable=False,
)
app.command(DEFAULT_COMMAND, cls=FlagCommand)(fit_command)
app.command("propose", cls=FlagCommand)(propose)
app.command("status", cls=FlagCommand)(status)
