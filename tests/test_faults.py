"""Faults during a run, with real processes: signals, write failures, lost tracking, live and malformed files.

Each test starts a real ``robctl run`` subprocess. Its stderr is a pseudo-
terminal, so robctl draws its progress bar there; the tests wait for the
bar (the simulation is running) or for a file, with generous deadlines,
never for a fixed time. Write failures are real: the subprocess runs under
``RLIMIT_FSIZE`` with SIGXFSZ ignored, so a write past the limit fails with
EFBIG as on a full disk.
"""

from __future__ import annotations

import json
import os
import pty
import re
import resource
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml

from conftest import small_spec
from robctl.controllers import Controller
from robctl.experiment import build_experiment
from robctl.runner import run_controller, run_loaded
from robctl.spec import load_spec

DEADLINE_S = 120.0
ANSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]")  # terminal control sequences (colours, cursor)


class Robctl:
    """A ``robctl`` subprocess with stdout piped and stderr on a pseudo-terminal."""

    def __init__(self, args: list[str], cwd: Path, preexec_fn=None) -> None:
        master, slave = pty.openpty()
        env = {**os.environ, "PYTHONUNBUFFERED": "1", "PYTHONDONTWRITEBYTECODE": "1", "TERM": "xterm",
               "COLUMNS": "200"}
        env.pop("ROBCTL_DEBUG", None)
        self.proc = subprocess.Popen([sys.executable, "-m", "robctl", *args], stdout=subprocess.PIPE,
                                     stderr=slave, stdin=subprocess.DEVNULL, env=env, cwd=cwd, text=True,
                                     preexec_fn=preexec_fn)
        os.close(slave)
        self.master = master
        self.raw = b""

    def _read(self, timeout: float) -> bool:
        """Append what the terminal shows within ``timeout`` s; False at its end."""
        ready, _, _ = select.select([self.master], [], [], timeout)
        if not ready:
            return True
        try:
            chunk = os.read(self.master, 65536)
        except OSError:  # EIO: the child closed the terminal
            return False
        self.raw += chunk
        return bool(chunk)

    @property
    def err(self) -> str:
        """stderr so far, without terminal control sequences."""
        return ANSI.sub("", self.raw.decode(errors="replace")).replace("\r", "")

    def wait_for(self, text: str, deadline_s: float = DEADLINE_S) -> None:
        """Wait until ``text`` appears on stderr (fails if robctl ends first)."""
        end = time.monotonic() + deadline_s
        while text not in self.err:
            assert time.monotonic() < end, f"no {text!r} on stderr within {deadline_s} s: {self.err[-2000:]}"
            assert self._read(0.2) or text in self.err, f"robctl ended before {text!r}: {self.err[-2000:]}"

    def finish(self, deadline_s: float = DEADLINE_S) -> tuple[int, str, str]:
        """Exit code, stdout and stderr once the process has ended."""
        out, _ = self.proc.communicate(timeout=deadline_s)
        while self._read(0.5):
            pass
        os.close(self.master)
        return self.proc.returncode, out, self.err

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=30)


@pytest.fixture
def robctl(tmp_path):
    """Start robctl subprocesses in tmp_path; any still running at the end is killed."""
    started: list[Robctl] = []

    def start(*args, preexec_fn=None) -> Robctl:
        started.append(Robctl([str(a) for a in args], tmp_path, preexec_fn))
        return started[-1]

    yield start
    for r in started:
        r.kill()


def long_spec(**overrides) -> dict:
    """A planar2 run long enough (120 s simulated) to be interrupted."""
    return small_spec(trajectory={"kind": "sinusoid", "amplitude": [0.5, 0.4], "omega": [2.0, 3.0],
                                  "duration": 120.0}, **overrides)


def _runs(directory: Path) -> tuple[list[Path], list[Path]]:
    return sorted(directory.glob("*.h5")), sorted(directory.glob("*.partial"))


# -- signals -------------------------------------------------------------------------

@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_ends_a_run_cleanly(robctl, write_spec, tmp_path, sig):
    """SIGINT or SIGTERM mid-run: exit 1, no traceback, one finished file marked interrupted."""
    out = tmp_path / "out"
    run = robctl("run", write_spec(long_spec()), "--out", out)
    run.wait_for("%")  # the progress bar: the simulation is running
    run.proc.send_signal(sig)
    code, _, err = run.finish()
    assert code == 1, err
    assert "Traceback" not in err
    files, partials = _runs(out)
    assert len(files) == 1 and not partials
    name = signal.Signals(sig).name
    assert f"(interrupted: interrupted ({name}))" in err
    with h5py.File(files[0]) as f:
        assert f.attrs["status"] == "interrupted" and not f.attrs["complete"]
        assert f.attrs["reason"] == f"interrupted ({name})"
        rows = f["time"].shape[0]
        assert 0 < rows < 120_000 and f["q"].shape[0] == rows


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_stops_every_remaining_controller(robctl, write_spec, tmp_path, sig):
    """Three controllers; a signal during the second: the first file finished, the second interrupted, no third.

    The first (no torque, the arm falls) loses tracking within a fraction of
    a second; the second tracks for 120 s unless stopped.
    """
    spec = long_spec(controllers=[{"kind": "pd", "kp": 1e-9, "kd": 0.0, "label": "first"},
                                  {"kind": "computed_torque", "kp": 400, "kd": 40, "label": "second"},
                                  {"kind": "computed_torque", "kp": 100, "kd": 20, "label": "third"}],
                     simulation={"max_error": 0.3})
    del spec["controller"]
    out = tmp_path / "out"
    run = robctl("run", write_spec(spec), "--out", out)
    run.wait_for("second")  # its progress bar: the first run has ended, the second is running
    run.proc.send_signal(sig)
    code, _, err = run.finish()
    assert code == 1, err
    assert "Traceback" not in err
    files, partials = _runs(out)
    assert not partials
    statuses = {}
    for path in files:
        with h5py.File(path) as f:
            statuses[f.attrs["controller"]] = (f.attrs["status"], bool(f.attrs["complete"]), f.attrs["reason"])
    name = signal.Signals(sig).name
    assert statuses["second"] == ("interrupted", False, f"interrupted ({name})"), statuses
    assert statuses["first"][:2] == ("diverged", False) and statuses["first"][2].startswith("lost tracking")
    assert set(statuses) == {"first", "second"}, err
    assert "not run (interrupted): third" in err
