"""Run files on disk equal the in-memory signals: across flush blocks, and in a `.partial` left by SIGKILL.

The simulator flushes every `robctl.sim.FLUSH_EVERY` rows (the HDF5 chunk
length, `robctl.runlog.CHUNK_ROWS`); the README states the same number.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys

import numpy as np
import pytest
import yaml

from robctl.experiment import build_experiment
from robctl.runlog import CHUNK_ROWS, read_run
from robctl.runner import run_loaded, series_layout
from robctl.sim import FLUSH_EVERY, simulate
from robctl.spec import load_spec, spec_from_data
from tests.helpers import ROOT, partial_rows, small_spec, wait_for

WALL_CLOCK = {"controller/step_time_s"}  # measured per run: never equal between two runs


def in_memory(spec: dict, duration: float | None = None):
    """Simulate ``spec`` (optionally only its first ``duration`` s) without a file: (buffers, flush calls)."""
    data = dict(spec, simulation={**spec.get("simulation", {}), "duration": duration}) if duration else spec
    exp = build_experiment(spec_from_data(data, None, "<memory>", None))
    ctrl = exp.make_controller(0)
    buffers = {name: np.zeros((exp.n_samples, *s.shape)) for name, s in series_layout(exp, ctrl).items()}
    buffers["time"][:], buffers["q_des"][:] = exp.time, exp.reference.q
    buffers["dq_des"][:], buffers["ddq_des"][:] = exp.reference.dq, exp.reference.ddq
    flushes: list[int] = []
    result = simulate(exp, ctrl, buffers, flushes.append)
    assert result.status == "ok"
    return buffers, flushes


def long_spec(duration: float) -> dict:
    return small_spec(
        name="long",
        trajectory={"kind": "sinusoid", "amplitude": [0.5, 0.4], "omega": [2.0, 3.0], "duration": duration},
        sensors={"dt": 1e-3, "position_noise": 1e-4, "torque_noise": 0.01},
    )


def test_a_run_of_more_than_two_flush_blocks_matches_the_in_memory_signals_row_for_row(write_spec, tmp_path):
    rows = 2 * FLUSH_EVERY + 777
    spec = long_spec(rows * 1e-3)
    (result,) = run_loaded(load_spec(write_spec(spec)), out_dir=tmp_path)
    assert result.status == "ok"
    data = read_run(result.path, series=True)
    memory, flushes = in_memory(spec)
    assert flushes == [FLUSH_EVERY, 2 * FLUSH_EVERY]
    assert set(data.series) == set(memory)
    for name, series in memory.items():
        assert data.series[name].shape == series.shape == (rows, *series.shape[1:]), name
        if name not in WALL_CLOCK:
            np.testing.assert_array_equal(data.series[name], series, err_msg=name)
    assert np.all(data.series["controller/step_time_s"] > 0)


@pytest.mark.slow  # a robctl subprocess, killed
def test_a_sigkilled_run_leaves_a_partial_file_with_whole_blocks_equal_to_the_in_memory_rows(tmp_path):
    spec = long_spec(300.0)
    path = tmp_path / "long.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "robctl", "run", str(path), "--out", str(out)],
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        partial = wait_for(lambda: next(out.glob("*.h5.partial"), None), "the .partial file", proc)
        wait_for(lambda: partial_rows(partial) >= 2 * FLUSH_EVERY, "two flushed blocks", proc)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    assert not list(out.glob("*.h5")), "a killed run must not be published"
    data = read_run(partial, series=True)
    assert data.abandoned and data.attrs["status"] == "interrupted" and not data.attrs["complete"]  # writer gone
    rows = data.series["time"].shape[0]
    assert rows % FLUSH_EVERY == 0 and 2 * FLUSH_EVERY <= rows < 300_000
    memory, _ = in_memory(spec, duration=rows * 1e-3)
    for name, series in memory.items():
        assert data.series[name].shape[0] == rows, name
        if name not in WALL_CLOCK:
            np.testing.assert_array_equal(data.series[name], series, err_msg=name)


def test_readme_and_code_agree_on_the_flush_interval():
    readme = (ROOT / "README.md").read_text()
    stated = re.findall(r"flushed every (\d+) samples", readme)
    assert stated == [str(FLUSH_EVERY)], stated
    assert FLUSH_EVERY == CHUNK_ROWS
