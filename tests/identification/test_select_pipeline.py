"""``identification.select`` of a spec, end to end: each test a robctl run, the loop, the report, the resume.

The planted violation region (measured on planar2, 4 ms, tests of 0.02 rad
amplitude, omega in [4, 30] rad/s): the driving loop is a lightly damped
computed torque (kp 225, kd 3, so ζ = 0.1) on a nominal model with a 1 kg
payload for the plant's 2.5 kg, so its tracking error ‖e‖ peaks near 13 rad/s
(0.18 rad, against 0.04 at 4 rad/s and 0.1 above 17 rad/s); the true plant
has an unmodelled error-dependent disturbance (``disturbance:
error_polynomial``, 1e5 N·m/rad⁵ · ‖e‖⁵, seed 000's class of uncertainties
bounded by a polynomial in the error norm) that is negligible except where
‖e‖ is large. A set fitted to tests outside the band is violated from 11.6
to 14.8 rad/s (objective up to +1.5) and nowhere else; without the
disturbance no test of that sweep violates (max objective −0.07).

Elastic joints (``unmodelled: elastic``) were measured first: with the
link-side sensors of the driving loop, joints soft enough to resonate inside
the space destabilise the loop, and stiff ones act only at the top of the
frequency range, where the rigid plant's own extrapolation also violates a
set fitted below it: no band the rigid plant does not have.
"""

from __future__ import annotations

import copy
import json
import os
import shutil
import signal
import subprocess
import sys
import time

import h5py
import pytest
import yaml

from robctl.pipeline import run_spec
from robctl.pipeline_select import run_test_tasks
from robctl.spec import load_spec
from tests.helpers import subprocess_env, wait_for

BAND_RAD_S = (11.0, 15.0)
"""Test frequencies where the planted disturbance violates a set fitted outside them (measured, module docstring)."""


def select_spec(**select) -> dict:
    """planar2 with the planted disturbance; an identification step of tests only (no excitation)."""
    options = {
        "kind": "bayesian",
        "budget": 20,
        "initial": 4,
        "length_scale": 0.1,
        "space": {
            "trajectory": {
                "kind": "sinusoid",
                "offset": [0.0, 0.5],
                "amplitude": [0.02, 0.02],
                "phase": 0.0,
                "duration": 2.0,
            },
            "bounds": {"omega": [4.0, 30.0]},
        },
    }
    options.update(select)
    controller = {"kind": "computed_torque", "kp": 225, "kd": 3}
    return {
        "name": "sel",
        "seed": 3,
        "robot": "planar2",
        "uncertainty": {"payload": {"link": "tool", "mass": [0.0, 5.0]}},
        "nominal": {"payload": 1.0},
        "plant": {"payload": 2.5},
        "disturbance": {"kind": "error_polynomial", "coefficients": [0, 0, 0, 0, 0, 1.0e5]},
        "trajectory": {
            "kind": "sinusoid",
            "offset": [0.0, 0.5],
            "amplitude": [0.3, 0.3],
            "omega": 1.5,
            "duration": 0.2,
        },
        "sensors": {"dt": 0.004, "torque_noise": 0.05, "position_noise": 1.0e-5},
        "controller": controller,
        "identification": {
            "controller": controller,
            "fit": {"structure": {"payload": {"link": "tool", "mass": [0.0, 5.0]}}, "safety_factor": 1.5},
            "select": options,
        },
    }


def _comparable(block: dict) -> dict:
    """The select block without what depends on where and when it ran (file names)."""
    block = copy.deepcopy(block)
    for row in block["tests"]:
        row.pop("file")
    return block


def test_the_loop_finds_the_planted_band_and_stops_below_p(write_spec, tmp_path):
    outcome = run_spec(load_spec(write_spec(select_spec())), out_dir=tmp_path / "runs").identification
    block = outcome.report["select"]
    tests = block["tests"]
    low, high = BAND_RAD_S
    inside = [t for t in tests if low <= t["parameters"]["omega"] <= high]
    # a test in the band violates the set of its time and its data join the training set; none outside does
    assert any(t["violated"] and t["added"] for t in inside), tests
    assert all(low <= t["parameters"]["omega"] <= high for t in tests if t["violated"]), tests
    assert all(t["origin"] == "bayesian" for t in tests[block["initial"] :])
    added = {t["file"] for t in tests if t["added"]}
    assert added == {str(p) for p in outcome.train_files}
    assert [str(p) for p in outcome.test_files] == [t["file"] for t in tests]
    assert all(f"sel-identify-test{t['index']}-" in t["file"] for t in tests)
    # the stop rule fired before the budget was spent, with the GP's max P(violation) below p
    stop = block["stop"]
    assert stop["reason"] == "probability" and stop["tests"] == len(tests) < block["budget"], stop
    assert stop["max_probability"] < block["stop_probability"]
    # the final set contains every test (each objective against it is <= 0)
    assert all(t["objective"] <= 0 for t in tests), tests
    assert outcome.training_containment == 1.0


def test_a_test_has_its_own_seed_from_its_index():
    from robctl.pipeline_specs import test_seed

    assert test_seed(3, 0) == test_seed(3, 0) != test_seed(3, 1)
    assert len({test_seed(3, i) for i in range(20)}) == 20


@pytest.mark.slow  # a local Dask cluster of two worker processes
def test_results_do_not_depend_on_the_number_of_workers(write_spec, tmp_path, cli):
    spec = write_spec(select_spec(batch=2, budget=10))
    alone = run_spec(load_spec(spec), out_dir=tmp_path / "one").identification.report["select"]
    result = cli("run", spec, "--workers", "2", "--json", "--out", tmp_path / "two")
    assert result.exit_code == 0, result.stderr
    assert "campaign" not in result.stderr  # --workers went to the tests, not to a campaign
    two = json.loads(result.stdout)["identification"]["report"]["select"]
    assert len(alone["tests"]) > alone["initial"]  # a round of two tests ran in parallel at least once
    assert _comparable(alone) == _comparable(two)
    assert all("/two/" in t["file"] for t in two["tests"])


def test_run_json_and_terminal_table(write_spec, tmp_path, cli):
    spec = write_spec(select_spec(budget=6))
    result = cli("run", spec, "--json", "--out", tmp_path / "runs")
    assert result.exit_code == 0, result.stderr
    step = json.loads(result.stdout)["identification"]
    block = step["report"]["select"]
    assert {"kind", "budget", "dimensions", "tests", "rounds", "stop", "first_violation"} <= set(block)
    assert step["test_files"] == [t["file"] for t in block["tests"]]
    assert block["dimensions"] == [{"name": "omega", "low": 4.0, "high": 30.0, "unit": "rad/s"}]


def test_the_tests_table_never_cuts_a_number_at_80_columns(write_spec, tmp_path):
    from typer.testing import CliRunner

    from robctl.cli import app
    from robctl.metrics import format_value

    spec = select_spec(budget=5)
    spec["identification"]["select"]["space"]["trajectory"].pop("amplitude")
    spec["identification"]["select"]["space"]["bounds"] = {
        "omega": [4.0, 30.0],
        "amplitude": [[0.0123456, 0.0234567], [0.0111111, 0.0199999]],
    }
    result = CliRunner().invoke(
        app,
        ["run", str(write_spec(spec)), "--out", str(tmp_path / "runs")],
        env={"COLUMNS": "80"},
        terminal_width=80,
        catch_exceptions=False,
    )
    assert result.exit_code == 0, result.stderr
    text = result.stdout
    start = text.index("identification.select")
    table = text[start : text.index("first violation", start)]
    tokens = {t.strip("│┃") for line in table.splitlines() for t in line.split()}
    outcome_files = sorted((tmp_path / "runs").glob("sel-identified-*.yaml"))
    raw = yaml.safe_load(outcome_files[-1].read_text())
    block = raw["provenance"]["report"]["select"]
    assert len(block["tests"]) == 5
    for t in block["tests"]:
        for name, value in t["parameters"].items():
            assert f"{name}={format_value(value)}" in tokens, (name, value, table)
        if t["objective_when_run"] is not None:
            assert format_value(t["objective_when_run"]) in tokens
    assert format_value(block["stop"]["max_probability"]) in text.split()
    first = block["first_violation"]
    expected = f"test #{first - 1}, the" if first else "first violation none"
    assert expected in " ".join(text.split()), text  # the table's # column, whatever the line breaks
    assert "…" not in table and max(len(line.rstrip()) for line in table.splitlines()) <= 80


def _line_of(text: str, key: str, after: str | None = None) -> int:
    """1-based line of ``key:`` in ``text`` (the first after the line holding ``after:``)."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if f"{after}:" in line) if after else 0
    return next(i for i, line in enumerate(lines) if i >= start and line.strip().startswith(f"{key}:")) + 1


@pytest.mark.parametrize(
    ("change", "key", "line_key", "hint"),
    [
        ({"space.bounds": {"omega": [44.0, 4.0]}}, "identification.select.space.bounds.omega", "omega", "low < high"),
        ({"space.bounds": {"omegaa": [4.0, 44.0]}}, "identification.select.space.bounds.omegaa", "omegaa", "omega"),
        ({"budget": 3, "initial": 4}, "identification.select", "select", "budget 3"),
    ],
    ids=["low-above-high", "unknown-parameter", "budget-below-initial"],
)
def test_a_bad_select_section_exits_2_naming_the_key_and_line(write_spec, tmp_path, cli, change, key, line_key, hint):
    spec = select_spec()
    select = spec["identification"]["select"]
    for path, value in change.items():
        if path == "space.bounds":
            select["space"]["bounds"] = value
        else:
            select[path] = value
    path = write_spec(spec)
    text = path.read_text()
    result = cli("run", path, "--out", tmp_path / "runs")
    assert result.exit_code == 2, (result.exit_code, result.stderr)
    err = result.stderr
    assert key in err and hint in err, err
    assert f"spec.yaml:{_line_of(text, line_key, 'select')}:" in err, err
    assert "Traceback" not in err and len(err.splitlines()) <= 20
    assert not list((tmp_path / "runs").glob("*-identify-test*"))  # refused before any test ran


def test_neither_excitation_nor_select_is_refused_naming_the_excitation(write_spec, tmp_path, cli):
    spec = select_spec()
    del spec["identification"]["select"]
    result = cli("run", write_spec(spec), "--out", tmp_path / "runs")
    assert result.exit_code == 2
    assert "identification.excitation" in result.stderr and "Traceback" not in result.stderr


def test_plants_without_an_excitation_are_refused(write_spec, tmp_path, cli):
    spec = select_spec()
    spec["identification"]["validation_plants"] = 2
    result = cli("run", write_spec(spec), "--out", tmp_path / "runs")
    assert result.exit_code == 2
    assert "identification.validation_plants" in result.stderr and "excitation" in result.stderr


def with_excitation(spec: dict) -> dict:
    """``spec`` with an excitation (a slow small sinusoid) whose run is baseline training data."""
    spec["identification"]["excitation"] = {
        "kind": "sinusoid",
        "offset": [0.0, 0.5],
        "amplitude": [0.01, 0.01],
        "omega": 10.0,
        "duration": 2.0,
    }
    return spec


def test_an_excitation_is_baseline_training_data(write_spec, tmp_path):
    spec = with_excitation(select_spec(budget=5))
    outcome = run_spec(load_spec(write_spec(spec)), out_dir=tmp_path / "runs").identification
    baseline = [p for p in outcome.train_files if "-identify-train1-" in p.name]
    assert len(baseline) == 1 and baseline[0] not in outcome.test_files
    tests = outcome.report["select"]["tests"]
    # with a baseline set, the initial tests are judged against it when they run
    assert all(t["objective_when_run"] is not None for t in tests)
    assert [row["file"] for row in outcome.report["data"]][0] == str(baseline[0])


def test_validate_checks_the_test_space(write_spec, cli):
    spec = select_spec()
    spec["identification"]["select"]["space"]["bounds"] = {"omega": [30.0, 4.0]}
    result = cli("validate", write_spec(spec))
    assert result.exit_code == 2
    assert "identification.select.space.bounds.omega" in result.stderr and "Traceback" not in result.stderr


def test_errors_of_a_test_name_the_spec_key_they_come_from(write_spec, tmp_path, cli):
    spec = select_spec()
    spec["identification"]["controller"] = {"kind": "computed_torque", "kp": -5, "kd": 3}
    path = write_spec(spec)
    result = cli("run", path, "--out", tmp_path / "runs")
    assert result.exit_code == 2 and "Traceback" not in result.stderr
    assert "identification.controller.kp" in result.stderr and "test 0" in result.stderr, result.stderr
    assert f"spec.yaml:{_line_of(path.read_text(), 'kp', 'identification')}:" in result.stderr
    # a test too short for the fit's filter: the test space's key
    spec = select_spec()
    spec["identification"]["select"]["space"]["trajectory"]["duration"] = 0.4
    result = cli("run", write_spec(spec, "short.yaml"), "--out", tmp_path / "short")
    assert result.exit_code == 2 and "Traceback" not in result.stderr
    assert "identification.select.space" in result.stderr and "too few samples" in result.stderr, result.stderr


def test_the_run_report_has_the_tests_table_and_the_stop_line():
    from robctl.report_identify import selection_section
    from tests.helpers import Page

    block = {
        "kind": "bayesian",
        "budget": 8,
        "initial": 2,
        "batch": 1,
        "seed": 0,
        "stop_probability": 0.05,
        "dimensions": [{"name": "omega", "low": 4.0, "high": 30.0, "unit": "rad/s"}],
        "tests": [
            {
                "index": 0,
                "origin": "sobol",
                "parameters": {"omega": 4.9},
                "objective_when_run": None,
                "violated": False,
                "added": True,
                "probability_when_chosen": None,
                "objective": -0.29,
            },
            {
                "index": 1,
                "origin": "bayesian",
                "parameters": {"omega": 12.68},
                "objective_when_run": 0.676,
                "violated": True,
                "added": True,
                "probability_when_chosen": 0.088,
                "objective": -0.17,
            },
        ],
        "first_violation": 2,
        "stop": {"reason": "probability", "tests": 2, "max_probability": 0.0031, "mean_probability": 0.0002},
    }
    html = selection_section(block)
    rows = [[cell for cell, _ in row] for row in Page(html).table_having("origin")]
    assert rows[0][:3] == ["#", "origin", "parameters"]
    assert rows[2][:7] == ["1", "bayesian", "omega = 12.68 rad/s", "0.088", "0.676", "yes", "yes"]
    assert "<b>probability</b> after 2 tests" in html and "0.0031" in html and "first violation test #1" in html


def test_a_report_of_the_run_file_alone_keeps_the_tests_table(write_spec, tmp_path, cli):
    """The set file not found beside a run (the run file copied alone): the test selection it recorded."""
    from tests.helpers import Page

    outcome = run_spec(load_spec(write_spec(select_spec(budget=5))), out_dir=tmp_path / "runs")
    alone = tmp_path / "alone" / outcome.runs[0].path.name
    alone.parent.mkdir()
    alone.write_bytes(outcome.runs[0].path.read_bytes())
    outcome.identification.set_path.rename(tmp_path / "moved.yaml")
    result = cli("report", alone, "--out", tmp_path / "alone.html")
    assert result.exit_code == 0, result.stderr
    html = (tmp_path / "alone.html").read_text()
    assert "is not found here" in html and "<h3>Test selection</h3>" in html
    rows = Page(html).table_having("origin")
    assert len(rows) == 1 + len(outcome.identification.report["select"]["tests"])


@pytest.mark.slow  # an external Dask scheduler and two worker processes
def test_the_tests_run_on_a_dask_scheduler(write_spec, tmp_path, cli):
    from tests.helpers import start_dask_cluster, stop_processes

    spec = write_spec(select_spec(batch=2, budget=8))
    alone = run_spec(load_spec(spec), out_dir=tmp_path / "one").identification.report["select"]
    address, procs = start_dask_cluster(2, tmp_path / "dask-logs")
    try:
        result = cli("run", spec, "--scheduler", address, "--json", "--out", tmp_path / "sched")
    finally:
        stop_processes(procs[1:] + procs[:1])
    assert result.exit_code == 0, result.stderr
    assert _comparable(json.loads(result.stdout)["identification"]["report"]["select"]) == _comparable(alone)


@pytest.mark.slow  # a robctl subprocess and a real signal
def test_sigterm_during_the_tests_ends_cleanly_and_says_what_is_kept(write_spec, tmp_path):
    """SIGTERM while the first test runs: exit 1, one line naming what is kept, its file readable and interrupted."""
    spec = select_spec()
    spec["identification"]["select"]["space"]["trajectory"]["duration"] = 120.0  # minutes unless stopped
    spec["simulation"] = {"substeps": 20}
    out = tmp_path / "runs"
    proc = subprocess.Popen(
        [sys.executable, "-m", "robctl", "run", str(write_spec(spec)), "--out", str(out)],
        env=subprocess_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        wait_for(lambda: list(out.glob("sel-identify-test0-*")), "the first test's run file", proc)
        time.sleep(0.5)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 1 and "Traceback" not in err, err
    said = " ".join(err.split())
    assert "interrupted: 0 identification test(s) finished, 1 interrupted" in said and "no set was written" in said
    assert f"--resume {out}" in said
    assert not list(out.glob("*-identified-*.yaml")) and not list(out.glob("*.partial"))
    (test0,) = out.glob("sel-identify-test0-*.h5")
    with h5py.File(test0) as f:
        assert f.attrs["status"] == "interrupted" and 0 < f["time"].shape[0]


# -- resume: ``robctl run --resume DIR`` takes the finished collection runs and tests in DIR (same resolved
# run spec, `robctl.runner.finished_output`); the loop is deterministic in the tests' data, so it replays the
# same choices and ends with the same tests and set as a run that was never interrupted.
def _recording(executed: list[int]):
    """A task runner that runs in process (`run_test_tasks`) and records which tests it ran."""

    def run(tasks):
        executed.extend(task.index for task in tasks)
        return run_test_tasks(tasks)

    return run


def _status(path) -> str:
    with h5py.File(path) as f:
        return f.attrs["status"]


def test_a_resume_takes_the_finished_tests_and_ends_as_an_uninterrupted_run(write_spec, tmp_path):
    spec = load_spec(write_spec(select_spec(budget=8)))
    whole = run_spec(spec, out_dir=tmp_path / "whole").identification
    n = len(whole.test_files)
    assert n > 6, whole.report["select"]["stop"]
    # what an interrupted step leaves: tests 0-3 finished, test 4 of an edited spec, test 5 interrupted,
    # and a FIFO under a test's name (never opened: reading it would block)
    left = tmp_path / "left"
    left.mkdir()
    for path in whole.test_files[:6]:
        shutil.copy(path, left)
    os.mkfifo(left / "sel-identify-test4-00000000T000000.000000Z.h5")
    edited, interrupted = left / whole.test_files[4].name, left / whole.test_files[5].name
    with h5py.File(edited, "r+") as f:
        f.attrs["spec_sha256"] = "0" * 64
    with h5py.File(interrupted, "r+") as f:
        f.attrs["status"] = "interrupted"
    before = sorted(left.iterdir())

    executed: list[int] = []
    resumed = run_spec(spec, out_dir=left, run_tasks=_recording(executed), reuse=True).identification

    assert executed == list(range(4, n))
    assert resumed.reused == tuple(left / path.name for path in whole.test_files[:4])
    assert _comparable(resumed.report["select"]) == _comparable(whole.report["select"])
    assert resumed.report["generators"] == whole.report["generators"]
    # nothing was overwritten or moved: the edited and the interrupted files are there as they were
    assert all(path.exists() for path in before)
    with h5py.File(interrupted) as f:
        assert f.attrs["status"] == "interrupted"
    assert len(list(left.glob("sel-identify-test5-*.h5"))) == 2


def test_a_resume_of_a_finished_step_runs_no_identification_run(write_spec, tmp_path, cli):
    path = write_spec(with_excitation(select_spec(budget=5)))
    out = tmp_path / "runs"
    first = run_spec(load_spec(path), out_dir=out).identification
    files = set(out.glob("sel-identify-*.h5"))

    result = cli("run", path, "--resume", out, "--json")

    assert result.exit_code == 0, result.stderr
    step = json.loads(result.stdout)["identification"]
    taken = [*first.train_files, *[p for p in first.test_files if p not in first.train_files]]
    assert sorted(step["reused_files"]) == sorted(str(p) for p in taken)
    assert set(out.glob("sel-identify-*.h5")) == files  # the excitation run and every test taken, none run
    assert f"resumed in {out}: {len(taken)} finished identification run(s) taken" in " ".join(result.stderr.split())
    assert step["report"]["generators"] == first.report["generators"]
    assert len(list(out.glob("sel-identified-*.yaml"))) == 2  # a new set file beside the first, never over it


def test_resume_needs_an_existing_directory(write_spec, tmp_path, cli):
    result = cli("run", write_spec(select_spec(budget=5)), "--resume", tmp_path / "nowhere")
    assert result.exit_code == 2
    assert "--resume" in result.stderr and "is not a directory" in result.stderr and "Traceback" not in result.stderr


def test_a_larger_budget_continues_a_finished_loop_as_a_fresh_one(write_spec, tmp_path):
    path = write_spec(select_spec(budget=5))
    out = tmp_path / "runs"
    run_spec(load_spec(path), out_dir=out)
    larger = ["identification.select.budget=7"]
    executed: list[int] = []
    resumed = run_spec(load_spec(path, larger), out_dir=out, run_tasks=_recording(executed), reuse=True)
    fresh = run_spec(load_spec(path, larger), out_dir=tmp_path / "fresh").identification
    assert executed == [5, 6]
    assert _comparable(resumed.identification.report["select"]) == _comparable(fresh.report["select"])


@pytest.mark.slow  # two robctl subprocesses and a real signal
def test_sigterm_then_resume_ends_as_an_uninterrupted_run(write_spec, tmp_path):
    """SIGTERM once two tests have finished; ``--resume`` takes them and the rest equals a run never interrupted."""
    data = select_spec(budget=6)
    data["simulation"] = {"substeps": 40}  # about 0.5 s a test, so the signal lands inside the loop
    path = write_spec(data)
    out = tmp_path / "runs"
    command = [sys.executable, "-m", "robctl", "run", str(path)]
    proc = subprocess.Popen([*command, "--out", str(out)], env=subprocess_env(), stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: list(out.glob("sel-identify-test1-*.h5")), "the second test's run file", proc)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 1 and f"--resume {out}" in " ".join(err.split()), err
    finished = [p for p in out.glob("sel-identify-test*.h5") if _status(p) == "ok"]
    assert 2 <= len(finished) < 6, finished
    assert f"interrupted: {len(finished)} identification test(s) finished" in " ".join(err.split()), err

    resumed = subprocess.run(
        [*command, "--resume", str(out), "--json"], env=subprocess_env(), capture_output=True, text=True, timeout=120
    )

    assert resumed.returncode == 0, resumed.stderr
    step = json.loads(resumed.stdout)["identification"]
    assert sorted(step["reused_files"]) == sorted(str(p) for p in finished)
    whole = run_spec(load_spec(path), out_dir=tmp_path / "whole").identification
    assert _comparable(step["report"]["select"]) == _comparable(whole.report["select"])
    assert step["report"]["generators"] == whole.report["generators"]


@pytest.mark.slow  # a robctl subprocess on another BLAS kernel
def test_the_choices_do_not_depend_on_the_cpus_linear_algebra_kernels(write_spec, tmp_path):
    """OpenBLAS's SSE3 kernels (``OPENBLAS_CORETYPE=Prescott``) round otherwise than this CPU's: same tests chosen."""
    path = write_spec(select_spec(budget=12, stop_probability=1e-6))
    here = run_spec(load_spec(path), out_dir=tmp_path / "here").identification.report["select"]
    other = subprocess.run(
        [sys.executable, "-m", "robctl", "run", str(path), "--out", str(tmp_path / "other"), "--json"],
        env={**subprocess_env(), "OPENBLAS_CORETYPE": "Prescott"},
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert other.returncode == 0, other.stderr
    there = json.loads(other.stdout)["identification"]["report"]["select"]
    assert len(here["tests"]) == len(there["tests"]) == 12
    assert [t["parameters"] for t in here["tests"]] == [t["parameters"] for t in there["tests"]]
    for mine, theirs in zip(here["tests"], there["tests"]):
        assert (mine["violated"], mine["added"]) == (theirs["violated"], theirs["added"])
        assert mine["objective"] == pytest.approx(theirs["objective"], rel=1e-9, abs=1e-12)


def test_the_api_resumes_as_the_cli(write_spec, tmp_path):
    import robctl

    path, out = write_spec(select_spec(budget=5)), tmp_path / "runs"
    robctl.run(path, out=out)
    files = sorted(out.glob("sel-identify-*.h5"))
    robctl.run(path, out=out, resume=True)
    assert sorted(out.glob("sel-identify-*.h5")) == files and len(files) == 5
    robctl.run(path, out=out)  # without resume every test runs again, in new files beside the old
    assert len(list(out.glob("sel-identify-*.h5"))) == 10
