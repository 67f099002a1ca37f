"""``robctl identify propose`` / ``status``: active identification on an emulated real robot.

The robot is planar2 carrying a payload (Pinocchio's inverse dynamics on the
proposed reference), with an unmodelled torque bump on joint 1 that acts only
when the test's frequency lies in a narrow band: a test there falsifies a set
fitted on tests outside it. Its logs are written the way robots write them:
jittered stamps, joints in another column order, a gap.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

BAND = (3.4, 3.9)
"""Frequencies, rad/s, where the unmodelled torque acts (the planted violation region)."""
BUMP_NM = 2.0
"""Amplitude of the unmodelled torque on joint 1, N·m."""
RATE_HZ = 200.0

SPACE = {
    "kind": "bayesian",
    "budget": 9,
    "initial": 3,
    "batch": 1,
    "stop_probability": 0.01,
    "seed": 0,
    "space": {
        "trajectory": {
            "kind": "sinusoid",
            "amplitude": [0.6, 0.5],
            "offset": [0.0, 0.3],
            "phase": 0.0,
            "duration": 3.0,
        },
        "bounds": {"omega": [0.5, 6.0]},
    },
}


def write_space(path: Path, options: dict | None = None) -> Path:
    path.write_text(yaml.safe_dump(options or SPACE, sort_keys=False))
    return path


def run_on_robot(proposal: Path, log: Path, seed: int = 0) -> Path:
    """Run a proposal (next.yaml and its next.csv) on the emulated robot; return the log's path (`robot_log`)."""
    document = yaml.safe_load(proposal.read_text())
    reference = np.genfromtxt(proposal.with_name(document["test"]["csv"]), delimiter=",", names=True)
    omega = document["test"]["parameters"]["omega"]
    return robot_log(document["trajectory"], reference["t"], BAND[0] <= omega <= BAND[1], log, seed)


def robot_log(trajectory: dict, times: np.ndarray, in_band: bool, log: Path, seed: int) -> Path:
    """The log the emulated robot writes when it tracks ``trajectory`` at the nominal ``times``, s.

    The robot tracks the reference exactly and samples at jittered stamps
    (±20 % of a step), so the log holds the reference at those stamps and the
    true plant's torque (planar2 with a 1.5 kg payload: Pinocchio RNEA), plus
    the unmodelled bump on joint 1 when ``in_band``, plus noise; columns
    ``t, tau_joint2, q_joint2, tau_joint1, q_joint1``; 25 samples dropped in
    the middle (a gap).
    """
    from pydantic import TypeAdapter

    from robctl.robots import load_robot
    from robctl.trajectories import TrajectorySpec, build_trajectory
    from robctl.uncertainty import point_mass_parameters

    robot = load_robot("planar2")
    theta = robot.theta_urdf.copy()
    theta[robot.body_slice("tool")] += point_mass_parameters(1.5, robot.link_placement("tool").translation)
    dynamics = robot.dynamics(theta)
    rng = np.random.default_rng(seed)
    stamps = times + rng.uniform(-0.2, 0.2, times.size) * (times[1] - times[0])
    stamps[0] = times[0]
    traj = build_trajectory(TypeAdapter(TrajectorySpec).validate_python(trajectory), robot.n)
    ref = traj.evaluate(stamps)
    tau = np.array([dynamics.inverse_dynamics(q, dq, ddq) for q, dq, ddq in zip(ref.q, ref.dq, ref.ddq)])
    if in_band:
        tau[:, 0] += BUMP_NM * np.sin(2.0 * stamps) ** 2
    tau += rng.normal(0.0, 0.02, tau.shape)
    keep = np.ones(stamps.size, dtype=bool)
    keep[stamps.size // 2 : stamps.size // 2 + 25] = False
    columns = {
        "t": stamps,
        "tau_joint2": tau[:, 1],
        "q_joint2": ref.q[:, 1],
        "tau_joint1": tau[:, 0],
        "q_joint1": ref.q[:, 0],
    }
    with log.open("w") as stream:
        stream.write(",".join(columns) + "\n")
        np.savetxt(stream, np.column_stack(list(columns.values()))[keep], delimiter=",", fmt="%.17g")
    return log


EXCITATION = {"kind": "fourier", "base_frequency": 0.2, "harmonics": 4, "amplitude": [0.8, 0.8], "seed": 2}
"""The baseline: a Fourier excitation (no omega: outside the band), 5 s."""


def baseline(folder: Path) -> Path:
    return robot_log(EXCITATION, np.arange(1001) / RATE_HZ, False, folder / "baseline.csv", 99)


PRIOR = "payload: {link: tool, mass: [0.0, 5.0]}\n"
"""The structure and prior fitted: the payload's mass, and the disturbance."""


def common(folder: Path, space: Path, tests: list[tuple[Path, Path]]) -> list:
    """The options every call shares: space, robot, rate, prior, β = 1.2, the baseline log, the tests."""
    prior = folder / "prior.yaml"
    if not prior.exists():
        prior.write_text(PRIOR)
    args = ["--space", space, "--robot", "planar2", "--rate", RATE_HZ, "--structure", prior, "--safety-factor", 1.2]
    base = folder / "baseline.csv"
    args.append(base if base.exists() else baseline(folder))
    for proposal, log in tests:
        args += ["--test", f"{proposal}={log}"]
    return args


def propose(cli, folder: Path, space: Path, tests: list[tuple[Path, Path]], name: str, *extra):
    result = cli(
        "identify", "propose", *common(folder, space, tests), "--out", folder / f"{name}.yaml", "--json", *extra
    )
    assert result.exit_code == 0, result.stderr
    return json.loads(result.stdout), folder / f"{name}.yaml"


def status(cli, folder: Path, space: Path, tests: list[tuple[Path, Path]]) -> dict:
    result = cli("identify", "status", *common(folder, space, tests), "--json")
    assert result.exit_code == 0, result.stderr
    return json.loads(result.stdout)


@pytest.mark.slow  # nine rounds of fits and Gaussian processes: the whole propose → robot → propose loop
def test_the_loop_finds_the_band_and_the_stop_rule_fires(cli, tmp_path):
    space = write_space(tmp_path / "space.yaml")
    tests: list[tuple[Path, Path]] = []
    found = None
    for k in range(SPACE["budget"]):
        report, proposal = propose(cli, tmp_path, space, tests, f"next{k}")
        (made,) = report["proposals"]
        assert made["index"] == k and made["origin"] == ("sobol" if k < SPACE["initial"] else "bayesian")
        tests.append((proposal, run_on_robot(proposal, tmp_path / f"log{k}.csv", seed=k)))
        if found is None and BAND[0] <= made["parameters"]["omega"] <= BAND[1]:
            found = k
    now = status(cli, tmp_path, space, tests)
    assert found is not None, "no test in the planted band"
    rows = {row["index"]: row for row in now["tests"]}
    assert rows[found]["violated"] and rows[found]["objective_when_run"] > 1.0  # it falsified the set before it
    assert rows[found]["added"] and rows[found]["objective"] < 0  # its data joined: the set now holds there
    assert [row["index"] for row in now["tests"]] == list(range(SPACE["budget"]))
    assert now["stop"]["holds"] and now["stop"]["max_probability"] < SPACE["stop_probability"]
    done = propose(cli, tmp_path, space, tests, "after")[0]
    assert done["proposals"] == [] and not (tmp_path / "after.yaml").exists()  # the budget is spent


def test_a_bad_space_file_names_the_key_and_line(cli, tmp_path):
    bad = tmp_path / "space.yaml"
    bad.write_text(
        "budget: 6\nspace:\n  trajectory: {kind: sinusoid, amplitude: 0.5, duration: 2.0}\n"
        "  bounds:\n    omega: [6.0, 0.5]\n"
    )
    result = cli(
        "identify", "propose", "--space", bad, "--robot", "planar2", "--rate", 100, "--out", tmp_path / "n.yaml"
    )
    assert result.exit_code == 2 and "Traceback" not in result.stderr
    assert f"{bad}:5: space.bounds.omega" in result.stderr, result.stderr
    bad.write_text(
        "budgte: 6\nspace: {trajectory: {kind: sinusoid, amplitude: 0.5, duration: 2.0}, bounds: {omega: [1, 2]}}\n"
    )
    result = cli("identify", "status", "--space", bad, "--robot", "planar2")
    assert result.exit_code == 2 and f"{bad}:1: budgte" in result.stderr, result.stderr


def test_the_csv_is_the_trajectory_at_the_rate_and_other_spaces_are_refused(cli, tmp_path):
    from pydantic import TypeAdapter

    from robctl.trajectories import TrajectorySpec, build_trajectory

    space = write_space(tmp_path / "space.yaml")
    result = cli(
        "identify", "propose", "--space", space, "--robot", "planar2", "--rate", 50, "--out", tmp_path / "next.yaml"
    )
    assert result.exit_code == 0, result.stderr
    document = yaml.safe_load((tmp_path / "next.yaml").read_text())
    table = np.genfromtxt(tmp_path / "next.csv", delimiter=",", names=True)
    assert list(table.dtype.names) == [
        "t",
        "q_joint1",
        "q_joint2",
        "dq_joint1",
        "dq_joint2",
        "ddq_joint1",
        "ddq_joint2",
    ]
    assert np.array_equal(table["t"], np.arange(151) / 50.0)  # 3 s at 50 Hz, both ends
    ref = build_trajectory(TypeAdapter(TrajectorySpec).validate_python(document["trajectory"]), 2).evaluate(table["t"])
    for kind, values in (("q", ref.q), ("dq", ref.dq), ("ddq", ref.ddq)):
        for j in range(2):
            assert np.array_equal(table[f"{kind}_joint{j + 1}"], values[:, j])  # 17 digits: bit for bit
    assert document["test"]["index"] == 0 and document["test"]["origin"] == "sobol"
    assert document["trajectory"]["omega"] == document["test"]["parameters"]["omega"]
    again = cli(
        "identify", "propose", "--space", space, "--robot", "planar2", "--rate", 50, "--out", tmp_path / "next.yaml"
    )
    assert again.exit_code == 2 and "exists" in again.stderr  # never overwritten without --force
    log = run_on_robot(tmp_path / "next.yaml", tmp_path / "log.csv")
    other = dict(SPACE, space={**SPACE["space"], "bounds": {"omega": [0.5, 5.0]}})
    other_file = write_space(tmp_path / "other.yaml", other)
    result = cli(
        "identify", "status", "--space", other_file, "--robot", "planar2", "--test", f"{tmp_path / 'next.yaml'}={log}"
    )
    assert (
        result.exit_code == 2 and f"{tmp_path / 'next.yaml'}" in result.stderr and "another test space" in result.stderr
    )
    twice = [f"--test={tmp_path / 'next.yaml'}={log}"] * 2
    result = cli("identify", "status", "--space", space, "--robot", "planar2", *twice)
    assert result.exit_code == 2 and "the same proposal" in result.stderr, result.stderr
    shown = cli(
        "identify", "status", "--space", space, "--robot", "planar2", "--test", f"{tmp_path / 'next.yaml'}={log}"
    )
    said = " ".join(shown.stdout.split())  # whatever the line breaks
    assert shown.exit_code == 0 and "the Gaussian process is fitted once the 3 space-filling tests have run" in said


def test_identify_stays_the_fit_and_lists_its_subcommands(cli, tmp_path, monkeypatch):
    data = baseline(tmp_path)
    fitted = cli("identify", data, "--robot", "planar2", "--test-end", "0", "--json")
    assert fitted.exit_code == 0 and json.loads(fitted.stdout)["robot"] == "planar2"
    shown = cli("identify", "--help")
    assert shown.exit_code == 0
    for word in ("propose", "status", "fit", "--safety-factor", "./propose"):
        assert word in shown.stdout, word
    (tmp_path / "propose").mkdir()
    (tmp_path / "propose" / "log.csv").write_bytes(data.read_bytes())
    monkeypatch.chdir(tmp_path)
    as_file = cli("identify", "./propose/log.csv", "--robot", "planar2", "--test-end", "0", "--json")
    assert as_file.exit_code == 0, as_file.stderr


def test_a_batch_writes_numbered_proposals_and_a_proposal_past_the_limits_is_flagged(cli, tmp_path):
    options = dict(
        SPACE, batch=2, space={**SPACE["space"], "trajectory": {"kind": "sinusoid", "amplitude": 1.0, "duration": 2.0}}
    )
    space = write_space(tmp_path / "space.yaml", options)
    result = cli(
        "identify",
        "propose",
        "--space",
        space,
        "--robot",
        "ur5",
        "--rate",
        20,
        "--out",
        tmp_path / "next.yaml",
        "--json",
    )
    assert result.exit_code == 0, result.stderr
    made = json.loads(result.stdout)["proposals"]
    assert [row["index"] for row in made] == [0, 1] and [Path(row["file"]).name for row in made] == [
        "next-1.yaml",
        "next-2.yaml",
    ]
    assert (
        all((tmp_path / name).exists() for name in ("next-1.csv", "next-2.csv"))
        and not (tmp_path / "next.yaml").exists()
    )
    assert made[0]["parameters"] != made[1]["parameters"]
    assert "leaves its URDF limit" in result.stderr  # |dq| up to 6 rad/s > ur5's 3.15


@pytest.mark.parametrize(
    ("edit", "words"),
    [
        (("index: 0", "index: -5"), "test.index: index -5 is negative"),
        (("origin: sobol", "origin: guess"), "test.origin: origin 'guess' is not one of sobol, bayesian, random"),
        (("probability: null", "probability: 1.5"), "test.probability: probability 1.5 is not a number in [0, 1]"),
        (("  duration: 3.0", "  duration: 4.0"), "trajectory: the trajectory is not the space's"),
    ],
)
def test_an_edited_proposal_is_refused_naming_the_key(cli, tmp_path, edit, words):
    space = write_space(tmp_path / "space.yaml")
    made = cli(
        "identify", "propose", "--space", space, "--robot", "planar2", "--rate", 100, "--out", tmp_path / "n.yaml"
    )
    assert made.exit_code == 0, made.stderr
    text = (tmp_path / "n.yaml").read_text()
    assert edit[0] in text
    (tmp_path / "n.yaml").write_text(text.replace(edit[0], edit[1]))
    log = baseline(tmp_path)
    result = cli("identify", "status", "--space", space, "--robot", "planar2", "--test", f"{tmp_path / 'n.yaml'}={log}")
    assert result.exit_code == 2 and "Traceback" not in result.stderr
    assert words in " ".join(result.stderr.split()), result.stderr


def test_two_proposals_of_one_index_are_refused(cli, tmp_path):
    space = write_space(tmp_path / "space.yaml")
    for name in ("a", "b"):  # proposed twice before the first ran: both are test 0
        assert (
            cli(
                "identify",
                "propose",
                "--space",
                space,
                "--robot",
                "planar2",
                "--rate",
                100,
                "--out",
                tmp_path / f"{name}.yaml",
            ).exit_code
            == 0
        )
    b = tmp_path / "b.yaml"
    b.write_text(
        b.read_text().replace("created:", "created: '2000-01-01'\n  was:")
    )  # another time stamp: not "the same"
    log, other = baseline(tmp_path), tmp_path / "other.csv"
    other.write_bytes(log.read_bytes() + b"\n")
    tests = ["--test", f"{tmp_path / 'a.yaml'}={log}", "--test", f"{b}={other}"]
    result = cli("identify", "status", "--space", space, "--robot", "planar2", *tests)
    assert result.exit_code == 2 and "test 0 is also" in result.stderr, result.stderr
