"""Losing the Dask scheduler or a worker mid-campaign, with real processes, bounded in time.

A SIGKILLed `dask scheduler` ends the campaign with one line and exit 1,
every finished run keeping its ``ok`` record; a SIGSTOPped local worker is
reported once its heartbeat is missing for ``--stall-timeout`` and its task
rerun elsewhere; Dask's scratch files stay inside the campaign directory.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from tests.helpers import (
    ROOT,
    process_writing_run,
    small_spec,
    start_dask_cluster,
    stop_processes,
    subprocess_env,
    wait_for,
)

DEADLINE_S = 120.0


def _campaign_spec(folder: Path, duration: float) -> Path:
    spec = small_spec(sensors={"dt": 0.001, "position_noise": 1e-4})
    spec["trajectory"]["duration"] = duration
    path = folder / "spec.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


def _robctl(*args, env=None) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "robctl", "run", *map(str, args)],
        cwd=ROOT,
        env=env or subprocess_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _finished(out: Path) -> list[Path]:
    return sorted(out.glob("*-campaign-*/runs/*.h5"))


@pytest.mark.slow
def test_a_killed_scheduler_ends_the_campaign_with_one_line_and_keeps_finished_runs(tmp_path):
    spec = _campaign_spec(tmp_path, 6.0)
    address, procs = start_dask_cluster(1, tmp_path / "logs")
    out = tmp_path / "out"
    proc = _robctl(spec, "--out", out, "--samples", "12", "--scheduler", address)
    try:
        wait_for(lambda: len(_finished(out)) >= 2, "two finished runs", proc, timeout=DEADLINE_S)
        before = {str(p) for p in _finished(out)}
        procs[0].send_signal(signal.SIGKILL)
        procs[0].wait(timeout=10)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
        stop_processes(procs)
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert proc.returncode == 1, stderr
    assert "Traceback" not in stderr, stderr
    lost = [line for line in lines if "lost" in line.lower()]
    assert len(lost) == 1 and address in lost[0], stderr
    directory = next(out.glob("*-campaign-*"))
    records = json.loads((directory / "campaign.json").read_text())["runs"]
    status = {r["file"]: r["status"] for r in records}
    assert before and all(status[f] == "ok" for f in before), status  # finished before the loss: kept ok
    after = {str(p) for p in _finished(out)}  # the worker may finish its run after the client gave up
    assert all(s in ("ok", "pending") for s in status.values()), status  # nothing finished is called failed
    assert all(f in after for f, s in status.items() if s == "ok"), status


def _children(pid: int) -> list[int]:
    """Child process ids of ``pid``, started by any of its threads (from /proc)."""
    children = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        with contextlib.suppress(OSError):
            children += [int(c) for c in (task / "children").read_text().split()]
    return children


@pytest.mark.slow
def test_a_stalled_local_worker_is_reported_and_its_run_rerun_with_scratch_in_the_campaign(tmp_path):
    spec = _campaign_spec(tmp_path, 8.0)
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    env = dict(subprocess_env(), TMPDIR=str(scratch), DASK_DISTRIBUTED__SCHEDULER__WORKER_TTL="2s")
    out = tmp_path / "out"
    proc = _robctl(spec, "--out", out, "--samples", "6", "--workers", "2", "--json", env=env)
    stopped = None
    try:
        stopped = wait_for(
            lambda: process_writing_run(_children(proc.pid), out), "a worker writing a run", proc, timeout=DEADLINE_S
        )
        inside = wait_for(lambda: list(out.glob("*-campaign-*/.dask-scratch")), "the scratch folder", proc)
        os.kill(stopped, signal.SIGSTOP)
        stdout, stderr = proc.communicate(timeout=DEADLINE_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
        if stopped is not None:
            with contextlib.suppress(ProcessLookupError):
                os.kill(stopped, signal.SIGKILL)
    assert proc.returncode == 0, stderr
    assert "Traceback" not in stderr, stderr
    stall = [line for line in stderr.splitlines() if "heartbeat" in line]
    assert len(stall) == 1 and "stalled" in stall[0] and "rerun" in stall[0], stderr
    report = json.loads(stdout)
    assert [r["status"] for r in report["runs"]] == ["ok"] * 6
    directory = inside[0].parent
    names = sorted(p.name for p in (directory / "runs").iterdir())
    assert len(names) == 6 and all(n.endswith(".h5") for n in names), names
    assert not list(scratch.iterdir()), list(scratch.iterdir())  # nothing of Dask's outside --out
    assert not (directory / ".dask-scratch").exists()
