"""``robctl run --resume DIR`` on a spec with ``identification:``: finished runs are taken, not run again.

A resume reads each collection run and test whose resolved spec matches a
finished run file in DIR (`robctl.runner.finished_output`); the active loop is
deterministic in the tests' data, so it replays the same choices and ends with
the same tests and the same set as a run that was never interrupted.
"""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys

import h5py
import pytest

from robctl.pipeline import run_spec
from robctl.pipeline_select import run_test_tasks
from robctl.spec import load_spec
from tests.helpers import subprocess_env, wait_for
from tests.identification.test_select_pipeline import _comparable, select_spec, with_excitation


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
    # what an interrupted step leaves: tests 0-3 finished, test 4 of an edited spec, test 5 interrupted
    left = tmp_path / "left"
    left.mkdir()
    for path in whole.test_files[:6]:
        shutil.copy(path, left)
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

    resumed = subprocess.run(
        [*command, "--resume", str(out), "--json"], env=subprocess_env(), capture_output=True, text=True, timeout=120
    )

    assert resumed.returncode == 0, resumed.stderr
    step = json.loads(resumed.stdout)["identification"]
    assert sorted(step["reused_files"]) == sorted(str(p) for p in finished)
    whole = run_spec(load_spec(path), out_dir=tmp_path / "whole").identification
    assert _comparable(step["report"]["select"]) == _comparable(whole.report["select"])
    assert step["report"]["generators"] == whole.report["generators"]
