"""Campaigns with real processes: an external `dask scheduler` with `dask worker`s, killed workers, signals.

Every wait polls files or processes with a generous deadline; nothing sleeps
for a fixed time to let something happen.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from robctl.campaign import deterministic_metrics, plan_campaign, read_campaign, run_campaign
from robctl.runlog import read_run
from robctl.spec import load_spec
from tests.helpers import ROOT, process_writing_run, small_spec, start_dask_cluster, stop_processes, subprocess_env

DEADLINE_S = 120.0


def _spec(duration: float) -> dict:
    spec = small_spec(sensors={"dt": 0.001, "position_noise": 1e-4})
    spec["trajectory"]["duration"] = duration
    return spec


def _wait_for(condition, what: str, timeout: float = DEADLINE_S, every: float = 0.05):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(every)
    raise AssertionError(f"timed out waiting for {what}")


@pytest.fixture(scope="module")
def dask_cluster(tmp_path_factory):
    """A scheduler and two workers, shared by this module's tests."""
    address, procs = start_dask_cluster(2, tmp_path_factory.mktemp("dask-logs"))
    yield address
    stop_processes(procs[1:] + procs[:1])


def _robctl(*args, **kwargs) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "robctl", "run", *map(str, args)],
        cwd=ROOT,
        env=subprocess_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kwargs,
    )


def _by_run(report: dict) -> dict:
    return {(r["plant"], r["group"]): deterministic_metrics(r["metrics"]) for r in report["runs"]}


@pytest.fixture(scope="module")
def campaign_spec(tmp_path_factory) -> Path:
    """A 6-plant campaign spec with runs of 8 s simulated (a fraction of a second each)."""
    path = tmp_path_factory.mktemp("spec") / "spec.yaml"
    path.write_text(yaml.safe_dump(_spec(8.0), sort_keys=False))
    return path


@pytest.fixture(scope="module")
def in_process(campaign_spec, tmp_path_factory) -> dict:
    """The metrics of the campaign run in process, by (plant, group)."""
    result = run_campaign(plan_campaign(load_spec(campaign_spec), tmp_path_factory.mktemp("local") / "c", 6))
    assert [r["status"] for r in result.records] == ["ok"] * 6
    return _by_run({"runs": result.records})


@pytest.mark.slow  # an external dask scheduler and workers
def test_external_scheduler_with_two_dask_workers_equals_in_process(
    cli, campaign_spec, in_process, tmp_path, dask_cluster
):
    result = cli(
        "run", campaign_spec, "--out", tmp_path / "remote", "--samples", "6", "--scheduler", dask_cluster, "--json"
    )
    assert result.exit_code == 0, result.stderr
    remote = json.loads(result.stdout)
    files = sorted(Path(remote["campaign"]).parent.glob("runs/*"))
    assert [f.suffix for f in files] == [".h5"] * 6 and all(read_run(f).attrs["complete"] for f in files)
    assert _by_run(remote) == in_process


@pytest.mark.slow  # an external dask scheduler and workers
def test_killed_dask_worker_then_resume_gives_one_file_per_run(cli, campaign_spec, in_process, tmp_path, dask_cluster):
    """SIGKILL the worker writing a run: Dask retries the task, which overwrites its own partial file."""
    from distributed import Client

    spec = campaign_spec
    out = tmp_path / "out"
    with Client(dask_cluster, timeout="60s") as client:
        pids = set(client.run(os.getpid).values())
    proc = _robctl(spec, "--out", out, "--samples", "6", "--scheduler", dask_cluster)
    try:
        victim = _wait_for(lambda: process_writing_run(pids, out), "the worker holding the partial file")
        os.kill(victim, signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=DEADLINE_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
    assert proc.returncode == 0, stderr
    directory = next(out.glob("*-campaign-*"))
    resumed = cli("run", spec, "--out", out, "--resume", directory, "--json")
    assert resumed.exit_code == 0, resumed.stderr
    report = json.loads(resumed.stdout)
    assert report["ran"] + report["skipped"] == 6
    names = sorted(p.name for p in (directory / "runs").iterdir())
    assert len(names) == 6 and all(n.endswith(".h5") and "-1" not in n[-6:] for n in names), names
    assert sorted(Path(r["file"]).name for r in report["runs"]) == names
    assert _by_run(report) == in_process


@pytest.mark.slow  # an external dask scheduler and workers
def test_workers_that_do_not_see_the_campaign_directory_are_refused(cli, write_spec, tmp_path):
    """A worker in its own mount namespace (tmpfs over the test directory) cannot write the run files."""
    hidden = tmp_path / "hidden"
    hidden.mkdir()
    wrap = [
        "unshare",
        "--mount",
        "--propagation",
        "private",
        "sh",
        "-c",
        f'mount -t tmpfs tmpfs "{hidden}" && exec "$0" "$@"',
    ]
    address, procs = start_dask_cluster(1, tmp_path / "logs", wrap=wrap)
    try:
        result = cli("run", write_spec(_spec(0.2)), "--out", hidden / "out", "--samples", "2", "--scheduler", address)
    finally:
        stop_processes(procs[1:] + procs[:1])
    assert result.exit_code == 2, result.stderr
    assert "cannot read and write" in result.stderr and "docs/cluster.md" in result.stderr
    assert not list(hidden.rglob("*.h5"))


@pytest.mark.slow  # robctl subprocesses with Dask workers
@pytest.mark.parametrize(
    "sig, workers, group", [(signal.SIGINT, 2, True), (signal.SIGTERM, 2, False), (signal.SIGTERM, 1, False)]
)
def test_a_signal_ends_a_running_campaign_cleanly(cli, write_spec, tmp_path, sig, workers, group):
    """Ctrl-C (SIGINT to the process group) or SIGTERM: runs finished as interrupted, campaign.json, exit 1."""
    spec = write_spec(_spec(10.0))
    out = tmp_path / "out"
    proc = _robctl(spec, "--out", out, "--samples", "4", "--workers", workers, start_new_session=True)
    try:
        _wait_for(lambda: next(out.glob("*/runs/*.partial"), None), "a run being written")
        if group:
            os.killpg(proc.pid, sig)
        else:
            proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=DEADLINE_S)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)
    assert proc.returncode == 1, stderr
    assert "Traceback" not in stderr and "interrupted" in stderr, stderr
    directory = next(out.glob("*-campaign-*"))
    stored = read_campaign(directory)
    statuses = [r["status"] for r in stored["runs"]]
    assert "interrupted" in statuses and set(statuses) <= {"ok", "interrupted", "pending"}, statuses
    runs = sorted((directory / "runs").iterdir())
    assert all(p.suffix == ".h5" for p in runs), runs  # no partial file left behind
    for record in stored["runs"]:
        if record["status"] == "interrupted":
            attrs = read_run(record["file"]).attrs
            assert attrs["status"] == "interrupted" and not attrs["complete"]
    assert _wait_for(lambda: not _children_alive(proc.pid), "the worker processes to end", timeout=30)
    resumed = cli("run", spec, "--out", out, "--resume", directory, "--json")
    assert resumed.exit_code == 0, resumed.stderr
    assert len(list((directory / "runs").glob("*.h5"))) == 4


def _children_alive(session: int) -> bool:
    """Whether any process of the session ``session`` (the campaign and its workers) still runs."""
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[3]) == session and fields[0] != "Z":
                return True
    return False


# -- the local cluster's workers: forked, with a worker's signals --------------------


def _worker_signals(client) -> dict[int, tuple]:
    """Each worker's pid → its SIGINT and SIGTERM dispositions."""
    pids = client.run(os.getpid)
    sigint, sigterm = client.run(signal.getsignal, signal.SIGINT), client.run(signal.getsignal, signal.SIGTERM)
    return {pids[a]: (sigint[a], sigterm[a]) for a in pids}


@pytest.mark.slow  # a local Dask cluster of two worker processes
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="workers are forked on Linux only")
def test_local_workers_are_forked_copies_with_a_workers_signals(tmp_path):
    """Forked (they hold the client's modules), SIGINT ignored and SIGTERM default, a restarted worker too.

    The client's SIGTERM handler (a campaign's) is in place while the workers
    fork: without `_reset_worker_signals` they would keep it and SIGTERM would
    not end them.
    """
    from robctl.campaign.cluster import DaskExecutor
    from robctl.interrupts import sigterm_as_keyboard_interrupt

    assert "tests.conftest" in sys.modules  # pytest's, in this process: a spawned worker would not import it
    with sigterm_as_keyboard_interrupt(), DaskExecutor(2, None, tmp_path) as executor:
        client = executor.client
        first = _worker_signals(client)
        assert len(first) == 2
        assert set(client.run(eval, "'tests.conftest' in __import__('sys').modules").values()) == {True}
        assert set(first.values()) == {(signal.SIG_IGN, signal.SIG_DFL)}
        victim = next(iter(first))
        os.kill(victim, signal.SIGKILL)  # the nanny forks a new worker, with the client's handlers installed
        restarted = _wait_for(lambda: _replaced(client, victim), "the killed worker's replacement")
        assert set(restarted.values()) == {(signal.SIG_IGN, signal.SIG_DFL)}
        survivor = next(pid for pid in restarted if pid in first)
        os.kill(survivor, signal.SIGTERM)  # a worker's SIGTERM ends it
        _wait_for(lambda: _dead(survivor), "SIGTERM to end the worker")


def _replaced(client, victim: int) -> dict[int, tuple] | None:
    """`_worker_signals` once two workers answer and ``victim`` is not one of them (None meanwhile)."""
    try:
        now = _worker_signals(client)
    except Exception:  # the dead worker's connection, while the scheduler notices
        return None
    return now if len(now) == 2 and victim not in now else None


def _dead(pid: int) -> bool:
    """The process ``pid`` has exited (gone, or a zombie not yet reaped)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(") ")[1][0] in "ZX"
    except (FileNotFoundError, IndexError):
        return True


def test_workers_start_method_follows_the_users_dask_setting(monkeypatch):
    from robctl.campaign.cluster import worker_start_method

    monkeypatch.delenv("DASK_DISTRIBUTED__WORKER__MULTIPROCESSING_METHOD", raising=False)
    assert worker_start_method() == ("fork" if sys.platform.startswith("linux") else "spawn")
    monkeypatch.setenv("DASK_DISTRIBUTED__WORKER__MULTIPROCESSING_METHOD", "forkserver")
    assert worker_start_method() == "forkserver"
