"""Campaigns: plant draws and seeds, sweeps, in-process vs Dask execution, failures, resume."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from robctl.campaign import (
    aggregate,
    deterministic_metrics,
    draw_plants,
    expand_sweeps,
    parse_sweep,
    plan_campaign,
    read_campaign,
    run_campaign,
)
from robctl.errors import SpecError
from robctl.runlog import read_run
from robctl.spec import load_spec
from tests.helpers import ROOT, small_spec, wait_for


def _spec(duration: float = 0.3, **overrides) -> dict:
    spec = small_spec(sensors={"dt": 0.001, "position_noise": 1e-4}, **overrides)
    spec["trajectory"]["duration"] = duration
    return spec


def _two_controllers(**overrides) -> dict:
    spec = _spec(
        controllers=[
            {"kind": "pd", "kp": 400, "kd": 40, "gravity_compensation": True},
            {"kind": "computed_torque", "kp": 400, "kd": 40},
        ],
        **overrides,
    )
    del spec["controller"]
    return spec


def _campaign(cli, spec_path, out, *args):
    result = cli("run", spec_path, "--out", out, "--json", *args)
    report = json.loads(result.stdout) if result.stdout else None
    return result, report


def _by_run(report) -> dict:
    return {(r["plant"], r["group"]): deterministic_metrics(r["metrics"]) for r in report["runs"]}


# -- planning ------------------------------------------------------------------------


def test_plant_draws_are_per_index_streams():
    plants, notes = draw_plants(8, "random", 3, spec_seed=5)
    deltas = np.array([p.delta for p in plants])
    assert deltas.shape == (8, 3) and np.all(np.abs(deltas) <= 1) and not notes
    assert len({tuple(d) for d in deltas}) == 8 and len({p.seed for p in plants}) == 8
    # plant i does not depend on how many plants are drawn (seeds travel with the index)
    fewer, _ = draw_plants(3, "random", 3, spec_seed=5)
    assert [p.delta for p in fewer] == [p.delta for p in plants[:3]]
    assert [p.seed for p in fewer] == [p.seed for p in plants[:3]]
    other, _ = draw_plants(3, "random", 3, spec_seed=6)
    assert other[0].delta != plants[0].delta


def test_vertices_grid_and_spec_plant():
    vertices, _ = draw_plants(None, "vertices", 2, 0)
    assert sorted(tuple(p.delta) for p in vertices) == [(-1, -1), (-1, 1), (1, -1), (1, 1)]
    more, _ = draw_plants(6, "vertices", 2, 0)
    assert [p.kind for p in more] == ["vertex"] * 4 + ["random"] * 2
    some, notes = draw_plants(2, "vertices", 2, 0)
    assert len(some) == 2 and "2 of the 4 vertices" in notes[0]
    many, _ = draw_plants(16, "vertices", 21, 0)  # 2^21 vertices: 16 distinct ones at random
    assert len({tuple(p.delta) for p in many}) == 16 and all(set(p.delta) <= {-1.0, 1.0} for p in many)
    grid, notes = draw_plants(8, "grid", 2, 0)
    assert len(grid) == 9 and "9 plants" in notes[0]
    assert sorted({p.delta[0] for p in grid}) == [-1.0, 0.0, 1.0]
    [spec_plant], _ = draw_plants(None, "random", 2, 7)
    assert spec_plant.delta is None and spec_plant.seed == 7
    with pytest.raises(SpecError):
        draw_plants(4, "random", 0, 0)


def test_sweeps_split_outside_brackets():
    assert parse_sweep("controller.kp=1,3,[10,20]") == ["controller.kp=1", "controller.kp=3", "controller.kp=[10,20]"]
    assert expand_sweeps(["a=1,2", "b=x,y"]) == [("a=1", "b=x"), ("a=1", "b=y"), ("a=2", "b=x"), ("a=2", "b=y")]
    assert expand_sweeps([]) == [()]
    for bad in ("controller.kp", "controller.kp=", "controller.kp=1,,2"):
        with pytest.raises(SpecError):
            parse_sweep(bad)


def test_plan_sweeps_only_controllers_that_have_the_parameter(write_spec, tmp_path):
    loaded = load_spec(write_spec(_two_controllers()))
    plan = plan_campaign(loaded, tmp_path / "c", 2, "random", ["controller.gravity_compensation=true,false"])
    groups = sorted({t.group for t in plan.tasks})
    assert groups == ["computed_torque", "pd (gravity_compensation=false)", "pd (gravity_compensation=true)"]
    assert len(plan.tasks) == 6  # computed torque runs once per plant, not once per setting
    task = plan.tasks[0]
    assert task.data["plant"] == {"delta": plan.plants[0].delta} and task.data["seed"] == plan.plants[0].seed
    assert "controllers" not in task.data and task.data["controller"]["kind"] == "pd"
    with pytest.raises(SpecError, match="did you mean 'kp'"):
        plan_campaign(loaded, tmp_path / "d", 2, "random", ["controller.kpp=1,2"])
    with pytest.raises(SpecError, match="unknown key"):
        plan_campaign(loaded, tmp_path / "d", 2, "random", ["sensors.dtt=1,2"])


def test_random_nominal_is_pinned_to_the_single_run_draw(cli, write_spec, tmp_path):
    spec = write_spec(_spec(nominal="random"))
    single = cli("run", spec, "--out", tmp_path / "single", "--json")
    nominal = read_run(json.loads(single.stdout)["runs"][0]["file"]).groups["nominal"]["theta"]
    result, report = _campaign(cli, spec, tmp_path, "--samples", "2")
    assert result.exit_code == 0, result.stderr
    for run in report["runs"]:
        data = read_run(run["file"])
        np.testing.assert_array_equal(data.groups["nominal"]["theta"], nominal)
        delta = read_campaign(Path(report["campaign"]))["plants"][run["plant"]]["delta"]
        uncertainty = data.groups["uncertainty"]
        expected = uncertainty["theta_center"] + uncertainty["generators"] @ np.array(delta)
        np.testing.assert_allclose(data.groups["plant"]["theta"], expected, rtol=1e-15)


# -- execution -------------------------------------------------------------------------


@pytest.mark.slow  # a local Dask cluster
def test_eight_plants_in_process_and_on_a_local_cluster_agree(cli, write_spec, tmp_path):
    spec = write_spec(_spec())
    one = cli("run", spec, "--out", tmp_path / "w1", "--samples", "8", "--workers", "1")
    assert one.exit_code == 0, one.stderr
    assert "RMS ‖e‖" in one.stdout and "median" in one.stdout and "worst" in one.stdout
    report1 = read_campaign(next((tmp_path / "w1").iterdir()))
    two, report2 = _campaign(cli, spec, tmp_path / "w2", "--samples", "8", "--workers", "2")
    assert two.exit_code == 0, two.stderr
    for report in (report1, report2):
        files = sorted(Path(report["runs"][0]["file"]).parent.glob("*.h5"))
        assert len(files) == 8 and all(read_run(f).attrs["complete"] for f in files)
        [row] = report["aggregate"]
        assert row["runs"] == row["ok"] == 8 and row["diverged"] == row["failed"] == 0
        assert set(row["stats"]["rms_error_rad"]) == {"median", "p95", "worst", "n"}
    # identical except the timing metrics (step time and real-time factor depend on the machine's load)
    assert _by_run(report1) == _by_run(report2)
    assert len({json.dumps(m["rms_error_rad"]) for m in _by_run(report1).values()}) == 8


@pytest.mark.slow  # a local Dask cluster
def test_existing_scheduler(cli, write_spec, tmp_path):
    import dask
    from distributed import LocalCluster

    spec = write_spec(_spec())
    _, local = _campaign(cli, spec, tmp_path / "local", "--samples", "3")
    with LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, protocol="tcp", host="127.0.0.1", dashboard_address=None
    ) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        result, remote = _campaign(
            cli, spec, tmp_path / "remote", "--samples", "3", "--scheduler", cluster.scheduler_address
        )
    assert result.exit_code == 0, result.stderr
    assert len(list(Path(remote["campaign"]).parent.glob("runs/*.h5"))) == 3
    assert _by_run(remote) == _by_run(local)
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        bad = cli("run", spec, "--out", tmp_path / "x", "--samples", "1", "--scheduler", "tcp://127.0.0.1:9")
    assert bad.exit_code == 2 and "cannot reach the Dask scheduler" in bad.stderr


def test_failed_runs_are_recorded_and_do_not_stop_the_campaign(cli, write_spec, tmp_path, monkeypatch):
    """A run that fails at run time (PD with kp=300 raises in compute, in-process) is recorded with its error."""
    from robctl.controllers.pd import PD

    original = PD.compute

    def failing(self, t, meas, ref):
        if t > 0.05 and self.params.kp == 300:
            raise RuntimeError("injected compute failure")
        original(self, t, meas, ref)

    monkeypatch.setattr(PD, "compute", failing)
    result, report = _campaign(
        cli, write_spec(_two_controllers()), tmp_path, "--samples", "2", "--sweep", "controller.kp=400,300"
    )
    assert result.exit_code == 1
    status = {(r["plant"], r["group"]): r["status"] for r in report["runs"]}
    assert len(status) == 8
    assert all(s == ("error" if g == "pd (kp=300)" else "ok") for (_, g), s in status.items())
    failed = [r for r in report["runs"] if r["status"] == "error"]
    assert len(failed) == 2 and all("injected compute failure" in r["error"] for r in failed)
    rows = {r["group"]: r for r in report["aggregate"]}
    assert rows["pd (kp=300)"]["failed"] == 2 and rows["pd (kp=400)"]["ok"] == 2
    assert "failed" in result.stderr
    stored = read_campaign(Path(report["campaign"]))
    assert [r["status"] for r in stored["runs"]] == [r["status"] for r in report["runs"]]


def test_sweep_value_a_constructor_rejects_is_exit_2_before_running(cli, write_spec, tmp_path, monkeypatch):
    """kp=-1 passes the schema but not the constructor: refused at plan time, once per setting, no run."""
    from robctl.controllers.computed_torque import ComputedTorque

    built = []
    original = ComputedTorque.__init__

    def counting(self, params, ctx):
        built.append(params.kp)
        original(self, params, ctx)

    monkeypatch.setattr(ComputedTorque, "__init__", counting)
    result, report = _campaign(
        cli, write_spec(_spec()), tmp_path / "out", "--samples", "3", "--sweep", "controller.kp=100,-1"
    )
    assert result.exit_code == 2 and report is None
    assert "--sweep controller.kp=-1" in result.stderr and "controller.kp" in result.stderr
    assert "Traceback" not in result.stderr
    assert built == [100, -1]  # first plant only, one construction per setting
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").rglob("*.h5"))
    overridden = cli(
        "run", write_spec(_spec()), "--out", tmp_path / "out", "--samples", "2", "--set", "controller.kd=-1"
    )
    assert overridden.exit_code == 2 and "controller.kd" in overridden.stderr
    assert "(from --set)" in overridden.stderr


def test_resume_after_damage_runs_only_the_missing(cli, write_spec, tmp_path):
    spec = write_spec(_spec())
    _, report = _campaign(cli, spec, tmp_path, "--samples", "6")
    directory = Path(report["campaign"]).parent
    files = sorted(directory.glob("runs/*.h5"))
    files[0].unlink()  # deleted
    files[1].write_bytes(b"not hdf5")  # corrupt
    with h5py.File(files[2], "r+") as f:  # interrupted
        f.attrs["status"], f.attrs["complete"] = "interrupted", False
    files[3].with_name(files[3].name + ".partial").write_bytes(b"")  # a leftover of a killed writer
    with h5py.File(files[4], "r+") as f:  # another spec
        f.attrs["spec_sha256"] = "0" * 64
    untouched = files[5]
    before = untouched.stat()
    result, resumed = _campaign(cli, spec, tmp_path, "--resume", directory)
    assert result.exit_code == 0, result.stderr
    assert resumed["ran"] == 4 and resumed["skipped"] == 2  # the options come from campaign.json
    flags = {Path(r["file"]).name: r["resumed"] for r in resumed["runs"]}
    assert flags == {f.name: f in (files[3], files[5]) for f in files}
    assert untouched.stat().st_mtime_ns == before.st_mtime_ns and untouched.stat().st_ino == before.st_ino
    assert all(read_run(f).attrs["complete"] for f in files)
    assert sorted(p.name for p in (directory / "stale").iterdir()) == sorted(
        [files[1].name, files[2].name, files[3].name + ".partial", files[4].name]
    )
    assert _by_run(resumed) == _by_run(report)


def test_interrupted_campaign_resumes(write_spec, tmp_path):
    loaded = load_spec(write_spec(_spec()))
    plan = plan_campaign(loaded, tmp_path / "c", 5)
    seen = []

    def stop_after_two(done, total, record):
        if record:
            seen.append(record["index"])
        if len(seen) == 2:
            raise KeyboardInterrupt

    first = run_campaign(plan, progress=stop_after_two)
    assert first.interrupted and first.ran == 2
    stored = read_campaign(plan.directory)
    assert [r["status"] for r in stored["runs"]] == ["ok", "ok", "pending", "pending", "pending"]
    assert aggregate(stored["runs"])[0]["pending"] == 3
    again = run_campaign(plan_campaign(loaded, tmp_path / "c", 5), resume=True)
    assert (again.ran, again.skipped, again.interrupted) == (3, 2, False)
    assert [r["resumed"] for r in again.records] == [True, True, False, False, False]
    with pytest.raises(SpecError, match="--resume"):
        run_campaign(plan)  # the directory holds runs: refuse to start over without --resume


@pytest.mark.slow  # a robctl subprocess
def test_killed_campaign_resumes_with_only_the_missing_runs(cli, write_spec, tmp_path):
    spec = write_spec(_spec(duration=3.0))
    out = tmp_path / "out"
    env = dict(os.environ, COLUMNS="100")
    proc = subprocess.Popen(
        [sys.executable, "-m", "robctl.cli.main", "run", str(spec), "--out", str(out), "--samples", "8"],
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        wait_for(lambda: len(list(out.glob("*/runs/*.h5"))) >= 2, "two finished campaign runs", proc)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait(timeout=60)
    directory = next(out.glob("*-campaign-*"))
    before = {f.name: f.stat().st_mtime_ns for f in directory.glob("runs/*.h5")}
    assert 2 <= len(before) < 8, before
    result, report = _campaign(cli, spec, out, "--resume", directory)
    assert result.exit_code == 0, result.stderr
    assert report["ran"] + report["skipped"] == 8 and report["skipped"] == len(before)
    after = {f.name: f.stat().st_mtime_ns for f in directory.glob("runs/*.h5")}
    assert len(after) == 8 and all(after[name] == t for name, t in before.items())


def test_aggregate_statistics_and_violations():
    def record(group, status, rms, soundness=None):
        metrics = {} if rms is None else {"rms_error_rad": rms, "max_torque_Nm": [rms, -2 * rms]}
        if soundness is not None:
            metrics["bound_soundness"] = soundness
        return {"group": group, "controller": group, "status": status, "metrics": metrics}

    records = [record("a", "ok", x, 1.0) for x in (0.1, 0.2, 0.3, 0.4)]
    records += [record("a", "ok", 0.5, 0.98), record("a", "diverged", 9.0), record("a", "error", None)]
    sampled = record("b", "ok", 0.1, 0.5)
    sampled["metrics"]["bound_guaranteed"] = False  # a sampled bound promises nothing
    beyond = record("b", "ok", 0.1)
    beyond["metrics"]["ultimate_within_bound"] = False
    row, other = aggregate(records + [sampled, beyond])
    assert (row["runs"], row["ok"], row["diverged"], row["failed"], row["violated"]) == (7, 5, 1, 1, 1)
    assert (other["guaranteed"], other["violated"]) == (1, 1)
    rms = row["stats"]["rms_error_rad"]
    assert rms["median"] == pytest.approx(0.3) and rms["worst"] == pytest.approx(0.5) and rms["n"] == 5
    assert rms["p95"] == pytest.approx(np.percentile([0.1, 0.2, 0.3, 0.4, 0.5], 95))
    assert row["stats"]["max_torque_Nm"]["worst"] == pytest.approx(1.0)  # largest |joint|
    sound = row["stats"]["bound_soundness"]
    assert sound["worst"] == pytest.approx(0.98)  # higher is better: worst is the minimum
    assert sound["p95"] == pytest.approx(np.percentile([1, 1, 1, 1, 0.98], 5))


# -- motor-driven robots ---------------------------------------------------------------


def _rled_spec(**overrides) -> dict:
    """A short rled1 run (0.1 s) with link and motor uncertainty (7 coefficients)."""
    spec = {
        "name": "rled_campaign",
        "seed": 11,
        "robot": "rled1",
        "nominal": "center",
        "plant": "center",
        "uncertainty": {
            "payload": {"link": "load", "mass": [0.0, 0.2]},
            "friction": {"viscous": [0.01, 0.025], "armature": [1.3e-3, 1.95e-3]},
            "motors": {"R": [4.0, 6.0], "L": [0.02, 0.03], "K_B": [0.81, 0.99], "K_T": [0.81, 0.99]},
        },
        "trajectory": {"kind": "sinusoid", "offset": 1.0, "amplitude": 1.0, "omega": 1.0, "duration": 0.1},
        "controller": {"kind": "pd", "kp": 40, "kd": 4, "current_loop": {"kp": 20.0, "ki": 100.0}},
    }
    spec.update(overrides)
    return spec


def test_campaign_plants_cover_the_motor_box(write_spec, tmp_path):
    """rled1, 3 plants: zonotope and motor box drawn together, each run file's /plant inside the set."""
    from robctl.robots import load_robot
    from robctl.uncertainty import build_uncertainty

    loaded = load_spec(write_spec(_rled_spec()))
    uset = build_uncertainty(loaded.spec.uncertainty, load_robot("rled1"))
    k, k_motors = uset.parameters.k, uset.motors.k
    assert (k, k_motors) == (3, 4) and len(uset.generator_names) == 7
    plan = plan_campaign(loaded, tmp_path / "c", 3)
    assert all(len(p.delta) == 7 for p in plan.plants)
    result = run_campaign(plan)
    assert [r["status"] for r in result.records] == ["ok"] * 3
    motors, hashes = [], set()
    for record, plant in zip(result.records, plan.plants):
        data = read_run(record["file"])
        phi = data.groups["plant"]["motors"]
        assert uset.motors.contains(phi) and data.groups["plant"]["in_set"]
        np.testing.assert_allclose(phi, uset.motors.point(plant.delta[k:]), rtol=1e-15)
        np.testing.assert_allclose(data.groups["plant"]["theta"], uset.parameters.point(plant.delta[:k]), rtol=1e-15)
        motors.append(phi)
        hashes.add(data.attrs["plant_sha256"])
    motors = np.array(motors)
    assert all(len(set(motors[:, i])) == 3 for i in range(4))  # R, L, K_B, K_T differ between plants
    assert len(hashes) == 3
    vertices, _ = draw_plants(None, "vertices", len(uset.generator_names), 0)
    assert len(vertices) == 2**7


def test_random_nominal_of_a_motor_robot_is_pinned_in_campaigns(write_spec, tmp_path):
    """nominal: random on rled1: a campaign task has the single run's nominal links and motors."""
    from robctl.experiment import build_experiment

    loaded = load_spec(write_spec(_rled_spec(nominal="random")))
    single = build_experiment(loaded)
    plan = plan_campaign(loaded, tmp_path / "c", 2)
    task = build_experiment(load_spec(write_spec(plan.tasks[0].data, "task.yaml")))
    np.testing.assert_array_equal(task.nominal.theta, single.nominal.theta)
    np.testing.assert_array_equal(task.nominal_motors.vector(), single.nominal_motors.vector())
    assert not np.allclose(single.nominal_motors.vector(), single.uncertainty.motors.center)


# -- caches, batching, worker count ------------------------------------------------------


@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_cached_experiments_and_controllers_run_exactly_as_fresh_ones(write_spec, tmp_path, monkeypatch):
    """A worker builds the robot, set, reference and each controller once; the runs equal fresh single runs."""
    from robctl.campaign.execute import clear_caches
    from robctl.campaign.store import summary_metrics
    from robctl.experiment import Experiment
    from robctl.runner import run_loaded
    from robctl.spec import spec_from_data

    spec = _spec(
        controllers=[
            {"kind": "adaptive_sliding_mode", "Lambda": 100, "Q": 25, "alpha": [0.07, 0.3, 0.3]},
            {"kind": "slotine_li", "Lambda": 5.0, "K": 40.0, "gamma": 0.5},
            {"kind": "r_alpha", "r": 0.3, "alpha": 2},
            {"kind": "computed_torque", "kp": 400, "kd": 40},
        ]
    )
    del spec["controller"]
    plan = plan_campaign(load_spec(write_spec(spec)), tmp_path / "c", 3)
    built = []
    original = Experiment.make_controller
    monkeypatch.setattr(Experiment, "make_controller", lambda self, i: built.append(i) or original(self, i))
    clear_caches()
    result = run_campaign(plan)
    assert [r["status"] for r in result.records] == ["ok"] * 12
    assert len(built) == 4  # one construction per controller, not per (plant, controller)
    for task, record in zip(result.plan.tasks, result.records):
        fresh_loaded = spec_from_data(task.data, {}, task.filename, Path(task.base_dir))
        (fresh,) = run_loaded(fresh_loaded, out_paths=[tmp_path / "fresh" / Path(task.path).name])
        assert deterministic_metrics(summary_metrics(fresh.summary)) == deterministic_metrics(record["metrics"])
        np.testing.assert_array_equal(
            read_run(fresh.path, ["tau"]).series["tau"], read_run(record["file"], ["tau"]).series["tau"]
        )


def test_short_runs_are_batched_by_estimated_cost():
    from robctl.campaign import RunTask, batch_tasks

    def tasks(costs):
        return [
            RunTask(i, i, "g", "pd", (), {}, "<spec>", None, f"/x/{i}.h5", "0", "k", c) for i, c in enumerate(costs)
        ]

    short = batch_tasks("c", tasks([0.05] * 40), workers=2)
    assert [len(b.tasks) for b in short] == [5] * 8  # 0.25 s each: at least 4 batches per worker
    assert [t.index for b in short for t in b.tasks] == list(range(40))  # plan order kept
    long = batch_tasks("c", tasks([1.0] * 6), workers=2)
    assert [len(b.tasks) for b in long] == [1] * 6
    mixed = batch_tasks("c", tasks([0.1] * 5 + [3.0] + [0.1] * 20), workers=1)
    assert all(sum(t.cost_s for t in b.tasks) <= 0.5 + 1e-9 or len(b.tasks) == 1 for b in mixed)
    assert sum(len(b.tasks) for b in mixed) == 26


def test_workers_auto_picks_in_process_for_short_campaigns(monkeypatch):
    from robctl.campaign import RunTask, choose_workers

    def tasks(n, cost):
        return [RunTask(i, i, "g", "pd", (), {}, "<spec>", None, f"/x/{i}.h5", "0", "k", cost) for i in range(n)]

    cores = len(os.sched_getaffinity(0))
    assert choose_workers("auto", tasks(8, 0.2)) == 1
    assert choose_workers("auto", tasks(1, 100.0)) == 1
    assert choose_workers("auto", tasks(32, 1.0)) == min(cores, 32)
    forked = sys.platform.startswith("linux") and cores >= 2  # 6 s: worth forked workers, not spawned ones
    assert choose_workers("auto", tasks(2, 3.0)) == (2 if forked else 1)
    monkeypatch.setenv("DASK_DISTRIBUTED__WORKER__MULTIPROCESSING_METHOD", "spawn")
    assert choose_workers("auto", tasks(2, 3.0)) == 1
    assert choose_workers("auto", tasks(2, 6.0)) == min(cores, 2)
    assert choose_workers(3, tasks(2, 1.0)) == 3
    with pytest.raises(SpecError):
        choose_workers(0, tasks(2, 1.0))


@pytest.mark.slow  # a local Dask cluster
def test_workers_option(cli, write_spec, tmp_path):
    spec = write_spec(_spec())
    result, report = _campaign(cli, spec, tmp_path / "a", "--samples", "2", "--workers", "auto")
    assert result.exit_code == 0, result.stderr
    assert report["workers"] == 1 and len(report["runs"]) == 2
    bad = cli("run", spec, "--out", tmp_path / "b", "--samples", "2", "--workers", "two")
    assert bad.exit_code == 2 and "--workers" in bad.stderr


# -- idempotent tasks, identity, campaign.json ----------------------------------------------


def test_a_retried_task_owns_its_path(write_spec, tmp_path):
    """A dead attempt's .partial is overwritten (no -1 copy); a finished file of the task is taken over."""
    from robctl.campaign import execute_task

    plan = plan_campaign(load_spec(write_spec(_spec())), tmp_path / "c", 2)
    task = plan.tasks[0]
    path = Path(task.path)
    path.parent.mkdir(parents=True)
    path.with_name(path.name + ".partial").write_bytes(b"\x89HDF left by a killed worker")
    first = execute_task(task)
    assert first["status"] == "ok" and first["file"] == task.path
    assert sorted(p.name for p in path.parent.iterdir()) == [path.name]
    stamp = path.stat().st_mtime_ns
    again = execute_task(task)  # Dask retried the task after its worker died having finished the run
    assert sorted(p.name for p in path.parent.iterdir()) == [path.name] and path.stat().st_mtime_ns == stamp
    assert deterministic_metrics(again["metrics"]) == deterministic_metrics(first["metrics"])


def test_resume_of_another_campaign_is_refused_and_changes_nothing(cli, write_spec, tmp_path):
    spec = write_spec(_spec())
    _, report = _campaign(cli, spec, tmp_path, "--samples", "3")
    directory = Path(report["campaign"]).parent
    stored = (directory / "campaign.json").read_bytes()
    files = {f.name: f.stat().st_mtime_ns for f in directory.glob("runs/*")}
    edited = _spec()
    edited["controller"]["kp"] = 300
    cases = [
        (write_spec(edited, "edited.yaml"), [], "controller.kp"),
        (spec, ["--set", "controller.kd=30"], "controller.kd"),
        (spec, ["--samples", "2"], "--samples: the campaign has 3, this resume 2"),
        (spec, ["--plants", "vertices"], "--plants: the campaign has random, this resume vertices"),
    ]
    for path, extra, what in cases:
        result = cli("run", path, "--out", tmp_path, "--resume", directory, *extra)
        assert result.exit_code == 2, (extra, result.stderr)
        assert "refusing to resume" in result.stderr and what in result.stderr, result.stderr
        assert "Traceback" not in result.stderr
    assert (directory / "campaign.json").read_bytes() == stored
    assert {f.name: f.stat().st_mtime_ns for f in directory.glob("runs/*")} == files
    assert not (directory / "stale").exists()
    same = cli("run", spec, "--out", tmp_path, "--resume", directory, "--json")
    assert same.exit_code == 0 and json.loads(same.stdout)["skipped"] == 3


def test_resume_of_a_campaign_without_identity_checks_the_run_hashes(cli, write_spec, tmp_path):
    """campaign.json of an older robctl (no identity): an edited spec is still refused, by the runs' hashes."""
    spec = write_spec(_spec())
    _, report = _campaign(cli, spec, tmp_path, "--samples", "2")
    path = Path(report["campaign"])
    stored = json.loads(path.read_text())
    del stored["identity"], stored["spec"]
    path.write_text(json.dumps(stored))
    refused = cli("run", spec, "--out", tmp_path, "--resume", path.parent, "--set", "controller.kp=300")
    assert refused.exit_code == 2 and "the spec differs" in refused.stderr
    accepted = cli("run", spec, "--out", tmp_path, "--resume", path.parent, "--json")
    assert accepted.exit_code == 0 and json.loads(accepted.stdout)["skipped"] == 2


def test_malformed_campaign_json_is_a_clear_error(cli, write_spec, tmp_path):
    spec = write_spec(_spec())
    for text in ("[1, 2]", '{"runs": 3}', "{", '{"spec_name": "small", "runs": [1]}'):
        directory = tmp_path / f"c{len(text)}"
        directory.mkdir()
        (directory / "campaign.json").write_text(text)
        result = cli("run", spec, "--out", tmp_path, "--resume", directory)
        assert result.exit_code == 2 and "not a campaign file" in result.stderr, result.stderr
        assert "Traceback" not in result.stderr


@pytest.mark.slow  # a robctl subprocess
def test_campaign_json_write_failure_keeps_the_old_file(write_spec, tmp_path):
    """A real write failure (RLIMIT_FSIZE in a subprocess): no truncated campaign.json, no .tmp left."""
    loaded = load_spec(write_spec(_spec()))
    plan = plan_campaign(loaded, tmp_path / "c", 4)
    run_campaign(plan)
    path = plan.directory / "campaign.json"
    before = path.read_bytes()
    assert len(before) > 4096
    script = (
        "import resource, sys\n"
        "from pathlib import Path\n"
        "from robctl.campaign import plan_campaign, read_campaign, write_campaign, CampaignWriteError\n"
        "from robctl.spec import load_spec\n"
        f"plan = plan_campaign(load_spec(Path({str(loaded.path)!r})), Path({str(plan.directory)!r}), 4)\n"
        f"records = read_campaign(plan.directory)['runs']\n"
        "resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))\n"
        "try:\n"
        "    write_campaign(plan, records + records, [])\n"
        "except CampaignWriteError as err:\n"
        "    print(err)\n"
        "    sys.exit(3)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
        env=dict(os.environ, PYTHONPATH=str(ROOT)),
    )
    assert done.returncode == 3, done.stderr
    assert "cannot write the campaign file" in done.stdout and "previous one is kept" in done.stdout
    assert path.read_bytes() == before
    assert sorted(p.name for p in plan.directory.iterdir()) == ["campaign.json", "runs"]
