"""Controllers reused across a campaign's runs: one per thread, ``reset()`` verified, results independent of workers.

Two test plugins (kind ``module:Class``, written to a temporary directory on
``sys.path`` and on the workers' ``PYTHONPATH``): `LeakyPI`, whose
``reset()`` forgets its integrator, and `ThreadProbe`, which fails a run when
two threads step one instance at once.
"""

from __future__ import annotations

import os
import textwrap
from pathlib import Path

import pytest
import yaml

from robctl.campaign import deterministic_metrics, plan_campaign, run_campaign
from robctl.campaign.execute import clear_caches
from robctl.spec import load_spec
from tests.helpers import ROOT, small_spec, start_dask_cluster, stop_processes

MODULE = "robctl_reuse_plugins"
PLUGINS = textwrap.dedent('''\
    """Test plugins of tests/campaign/test_reuse.py: a PID whose reset() forgets its integrator, a thread probe.

    The laws are PD (+ I) on e = q_d - q (seed 001_061f90cfaac33ab3.txt, Sec. II-B sign convention).
    """

    import time

    import numpy as np
    from pydantic import Field

    from robctl import Controller, ControllerParams
    from robctl.controllers.base import ControllerTags


    class LeakyPIParams(ControllerParams):
        """Gains of `LeakyPI`."""

        kp: float = Field(400.0, gt=0, description="position gain, N·m/rad")
        kd: float = Field(40.0, ge=0, description="velocity gain, N·m·s/rad")
        ki: float = Field(2000.0, ge=0, description="integral gain, N·m/(rad·s)")
        start_s: float = Field(0.0, ge=0, description="the integrator runs from this time on, s")


    class LeakyPI(Controller):
        """τ = kp e + kd ė + ki ∫e dt; reset() forgets to zero the integral (the bug under test)."""

        Params = LeakyPIParams
        tags = ControllerTags(description="PID whose reset() keeps the integrator (test plugin)")

        def __init__(self, params, ctx):
            super().__init__(params, ctx)
            self.integral = np.zeros(self.n)
            self._e = np.zeros(self.n)

        # no initial_state(): self.integral is per instance and reset() does not zero it

        def compute(self, t, meas, ref):
            p = self.params
            np.subtract(ref.q, meas.q, out=self._e)
            if t >= p.start_s:
                self.integral += self.ctx.dt * self._e
            self.command[:] = p.kp * self._e + p.kd * (ref.dq - meas.dq) + p.ki * self.integral


    class ThreadProbeParams(ControllerParams):
        """Gains of `ThreadProbe`."""

        kp: float = Field(400.0, gt=0, description="position gain, N·m/rad")
        kd: float = Field(40.0, ge=0, description="velocity gain, N·m·s/rad")
        sleep_s: float = Field(0.0005, ge=0, description="time spent in each step (GIL released), s")


    class ThreadProbe(Controller):
        """PD that raises when a second thread steps this instance while a first one is inside compute."""

        Params = ThreadProbeParams
        tags = ControllerTags(description="PD that detects concurrent steps of one instance (test plugin)")

        def __init__(self, params, ctx):
            super().__init__(params, ctx)
            self.busy = False

        def compute(self, t, meas, ref):
            if self.busy:
                raise RuntimeError("two threads stepped one ThreadProbe instance at once")
            self.busy = True
            try:
                time.sleep(self.params.sleep_s)
                self.command[:] = self.params.kp * (ref.q - meas.q) + self.params.kd * (ref.dq - meas.dq)
            finally:
                self.busy = False
''')


@pytest.fixture(scope="module")
def plugins(tmp_path_factory) -> Path:
    """The directory holding the plugin module, on ``sys.path`` and ``PYTHONPATH`` for this module's tests."""
    directory = tmp_path_factory.mktemp("plugins")
    (directory / f"{MODULE}.py").write_text(PLUGINS, encoding="utf-8")
    with pytest.MonkeyPatch.context() as mp:
        mp.syspath_prepend(str(directory))
        mp.setenv("PYTHONPATH", os.pathsep.join([str(directory), str(ROOT)]))
        yield directory


def _spec(controller: dict, duration: float = 0.3) -> dict:
    spec = small_spec(sensors={"dt": 0.001, "position_noise": 1e-4}, controller=controller)
    spec["trajectory"]["duration"] = duration
    return spec


def _write(tmp_path: Path, spec: dict) -> Path:
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


def _metrics(result) -> dict[int, dict]:
    return {r["plant"]: deterministic_metrics(r["metrics"]) for r in result.records}


LEAKY = {"kind": f"{MODULE}:LeakyPI", "label": "leaky"}


def _fresh_metrics(loaded, directory: Path, samples: int) -> dict[int, dict]:
    """Each run of the campaign run with empty caches (a freshly built controller per run), in ``directory``."""
    from robctl.campaign.execute import execute_task

    metrics = {}
    for task in plan_campaign(loaded, directory, samples).tasks:
        clear_caches()
        record = execute_task(task, None, "fresh")
        assert record["status"] == "ok", record
        metrics[task.plant] = deterministic_metrics(record["metrics"])
    clear_caches()
    return metrics


@pytest.mark.parametrize("start_s", [0.0, 0.1], ids=["dirty-within-the-check", "dirty-after-a-whole-run"])
def test_a_controller_whose_reset_keeps_state_is_rebuilt_for_every_run(plugins, tmp_path, start_s):
    """In process: every run equals a fresh controller's run, and the record says why it was rebuilt.

    ``start_s = 0.1``: the integrator runs only after the 25 steps the check
    makes at construction, so only the check on the first reuse (after a
    whole run) sees it.
    """
    loaded = load_spec(_write(tmp_path, _spec({**LEAKY, "start_s": start_s})))
    clear_caches()
    result = run_campaign(plan_campaign(loaded, tmp_path / "c", 4))
    assert [r["status"] for r in result.records] == ["ok"] * 4
    assert _metrics(result) == _fresh_metrics(loaded, tmp_path / "fresh", 4)
    assert len(result.warnings) == 1, result.warnings
    assert "leaky" in result.warnings[0] and "reset()" in result.warnings[0]
    assert "rebuilt for every run" in result.warnings[0]


def test_a_correct_controller_is_reused_without_a_warning(tmp_path, monkeypatch):
    """computed_torque: built once for four plants (the reset check costs steps, not a construction)."""
    from robctl.experiment import Experiment

    built = []
    original = Experiment.make_controller
    monkeypatch.setattr(Experiment, "make_controller", lambda self, i: built.append(i) or original(self, i))
    plan = plan_campaign(
        load_spec(_write(tmp_path, _spec({"kind": "computed_torque", "kp": 400, "kd": 40}))), tmp_path / "c", 4
    )
    built.clear()
    clear_caches()
    result = run_campaign(plan)
    assert [r["status"] for r in result.records] == ["ok"] * 4
    assert len(built) == 1 and result.warnings == []
    assert all(r["warning"] == "" for r in result.records)


def test_the_cli_prints_the_reset_warning_once(plugins, cli, tmp_path):
    result = cli("run", _write(tmp_path, _spec(LEAKY)), "--out", tmp_path / "out", "--samples", "3")
    assert result.exit_code == 0, result.stderr
    assert result.stderr.count("rebuilt for every run") == 1, result.stderr
    assert "Traceback" not in result.stderr


def test_each_thread_gets_its_own_controller(tmp_path):
    """Two threads leasing one key get two instances; each thread gets its own instance back."""
    import threading

    from robctl.campaign.reuse import ControllerCache
    from robctl.experiment import build_experiment

    exp = build_experiment(load_spec(_write(tmp_path, _spec({"kind": "computed_torque", "kp": 400, "kd": 40}))))
    cache = ControllerCache(4)
    got: dict[str, list] = {}
    barrier = threading.Barrier(2)

    def take(name: str) -> None:
        barrier.wait()
        got[name] = [cache.lease("key", exp).controller for _ in range(3)]

    threads = [threading.Thread(target=take, args=(name,)) for name in ("a", "b")]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert got["a"][0] is got["a"][1] is got["a"][2] and got["b"][0] is got["b"][1] is got["b"][2]
    assert got["a"][0] is not got["b"][0]
    assert cache.lease("key", exp).controller not in (got["a"][0], got["b"][0])  # this thread: a third one


def test_a_controller_that_raises_in_the_reset_check_still_runs_fresh(tmp_path, monkeypatch):
    """The check's steps raise: a fresh controller for the run and a warning naming the error, no exception."""
    from robctl.campaign import reuse
    from robctl.experiment import build_experiment

    exp = build_experiment(load_spec(_write(tmp_path, _spec({"kind": "computed_torque", "kp": 400, "kd": 40}))))
    cache = reuse.ControllerCache(4)

    def boom(controller, exp):
        raise FloatingPointError("boom")

    monkeypatch.setattr(reuse, "_first_steps", boom)
    first = cache.lease("key", exp)
    assert "raised FloatingPointError: boom" in first.warning and "rebuilt for every run" in first.warning
    second = cache.lease("key", exp)  # known: built afresh, no second warning
    assert second.warning == "" and second.controller is not first.controller


# -- real Dask workers ---------------------------------------------------------------------


@pytest.mark.slow
def test_results_do_not_depend_on_the_number_of_workers(plugins, tmp_path):
    """A controller whose reset() keeps its integrator: --workers 1 and --workers 2 give the same runs."""
    spec = load_spec(_write(tmp_path, _spec(LEAKY)))
    clear_caches()
    one = run_campaign(plan_campaign(spec, tmp_path / "one", 6), workers=1)
    two = run_campaign(plan_campaign(spec, tmp_path / "two", 6), workers=2)
    assert two.workers == 2
    assert [r["status"] for r in one.records + two.records] == ["ok"] * 12
    assert _metrics(one) == _metrics(two)
    assert one.warnings and two.warnings


@pytest.mark.slow
def test_a_two_thread_worker_never_steps_one_controller_from_two_threads(plugins, tmp_path):
    """An external `dask scheduler` and one `dask worker --nthreads 2`: every run ends ok (no concurrent step).

    On a shared controller the probe fails most runs ("two threads stepped
    one ThreadProbe instance at once").
    """
    from distributed import Client

    env = dict(os.environ, MPLBACKEND="Agg")  # PYTHONPATH: the plugins and this checkout (the fixture)
    spec = load_spec(_write(tmp_path, _spec({"kind": f"{MODULE}:ThreadProbe"}, duration=0.2)))
    address, procs = start_dask_cluster(1, tmp_path / "dask-logs", nthreads=2, env=env, timeout=60)
    try:
        with Client(address, timeout="60s") as client:
            assert list(client.nthreads().values()) == [2]
        result = run_campaign(plan_campaign(spec, tmp_path / "c", 6), scheduler=address)
    finally:
        stop_processes(procs[1:] + procs[:1])
    errors = [r["error"] for r in result.records if r["status"] != "ok"]
    assert errors == [], errors
    assert result.warnings == []
