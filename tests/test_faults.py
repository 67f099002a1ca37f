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
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from robctl.controllers import Controller
from robctl.experiment import build_experiment
from robctl.runner import run_controller, run_loaded
from robctl.spec import load_spec
from tests.helpers import small_spec

DEADLINE_S = 120.0
ANSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]")  # terminal control sequences (colours, cursor)


class Robctl:
    """A ``robctl`` subprocess with stdout piped and stderr on a pseudo-terminal.

    A thread drains the terminal all along, so that robctl never blocks
    writing its progress bar.
    """

    def __init__(self, args: list[str], cwd: Path, preexec_fn=None) -> None:
        master, slave = pty.openpty()
        env = {**os.environ, "PYTHONUNBUFFERED": "1", "PYTHONDONTWRITEBYTECODE": "1", "TERM": "xterm", "COLUMNS": "200"}
        env.pop("ROBCTL_DEBUG", None)
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "robctl", *args],
            stdout=subprocess.PIPE,
            stderr=slave,
            stdin=subprocess.DEVNULL,
            env=env,
            cwd=cwd,
            text=True,
            preexec_fn=preexec_fn,
        )
        os.close(slave)
        self.master = master
        self.raw = b""
        self.reader = threading.Thread(target=self._drain, daemon=True)
        self.reader.start()

    def _drain(self) -> None:
        while True:
            try:
                chunk = os.read(self.master, 65536)
            except OSError:  # EIO: the child closed the terminal
                return
            if not chunk:
                return
            self.raw += chunk

    @property
    def err(self) -> str:
        """stderr so far, without terminal control sequences."""
        return ANSI.sub("", self.raw.decode(errors="replace")).replace("\r", "")

    def wait_for(self, text: str, deadline_s: float = DEADLINE_S) -> None:
        """Wait until ``text`` appears on stderr (fails if robctl ends first)."""
        end = time.monotonic() + deadline_s
        while text not in self.err:
            assert time.monotonic() < end, f"no {text!r} on stderr within {deadline_s} s: {self.err[-2000:]}"
            assert self.proc.poll() is None or self.reader.is_alive(), f"robctl ended: {self.err[-2000:]}"
            time.sleep(0.05)

    def finish(self, deadline_s: float = DEADLINE_S) -> tuple[int, str, str]:
        """Exit code, stdout and stderr once the process has ended."""
        out, _ = self.proc.communicate(timeout=deadline_s)
        self.kill()
        return self.proc.returncode, out, self.err

    def kill(self) -> None:
        """Kill robctl if it still runs; close the terminal."""
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=30)
        self.reader.join(timeout=30)
        if self.master >= 0:
            os.close(self.master)
            self.master = -1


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
    """A planar2 run that takes minutes (120 s simulated, 20 RK4 substeps per sample) unless interrupted."""
    simulation = {"substeps": 20, **overrides.pop("simulation", {})}
    return small_spec(
        trajectory={"kind": "sinusoid", "amplitude": [0.5, 0.4], "omega": [2.0, 3.0], "duration": 120.0},
        simulation=simulation,
        **overrides,
    )


def _runs(directory: Path) -> tuple[list[Path], list[Path]]:
    return sorted(directory.glob("*.h5")), sorted(directory.glob("*.partial"))


# -- signals -------------------------------------------------------------------------


@pytest.mark.slow  # robctl subprocesses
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


@pytest.mark.slow  # robctl subprocesses
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_stops_every_remaining_controller(robctl, write_spec, tmp_path, sig):
    """Three controllers; a signal during the second: the first file finished, the second interrupted, no third.

    The first (no torque, the arm falls) loses tracking within a fraction of
    a second; the second tracks for 120 s unless stopped.
    """
    spec = long_spec(
        controllers=[
            {"kind": "pd", "kp": 1e-9, "kd": 0.0, "label": "first"},
            {"kind": "computed_torque", "kp": 400, "kd": 40, "label": "second"},
            {"kind": "computed_torque", "kp": 100, "kd": 20, "label": "third"},
        ],
        simulation={"max_error": 0.3},
    )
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


# -- write failures --------------------------------------------------------------------


def _file_size_limit(limit: int):
    """A preexec_fn: writes past ``limit`` bytes fail with EFBIG (SIGXFSZ ignored), as on a full disk."""

    def apply() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return apply


def _assert_left_files_readable(directory: Path) -> None:
    """Every file robctl left opens with h5py, and none claims to be complete."""
    for path in directory.glob("*"):
        with h5py.File(path, "r") as f:
            assert not f.attrs["complete"], path


@pytest.mark.slow  # robctl subprocesses
def test_write_failures_end_as_error_without_corrupt_files(robctl, write_spec, tmp_path):
    """A file-size limit at creation, mid-run and near the end: exit 1, one clear line, no corrupt file.

    The complete run's file size S (about 1.5 MB, varying by about 1 kB from
    run to run with the logged step times) is measured first; the limits are
    4 kB (the file cannot even be created), S/2 (a row flush fails) and
    S − 16 kB (the run's last write, when it finishes the file, fails).
    """
    spec = write_spec(
        small_spec(trajectory={"kind": "sinusoid", "amplitude": [0.5, 0.4], "omega": [2.0, 3.0], "duration": 10.0})
    )
    full = robctl("run", spec, "--out", tmp_path / "full")
    code, _, err = full.finish()
    assert code == 0, err
    [done] = (tmp_path / "full").glob("*.h5")
    size = done.stat().st_size
    for limit in (4096, size // 2, size - 16384):
        out = tmp_path / f"limit{limit}"
        run = robctl("run", spec, "--out", out, preexec_fn=_file_size_limit(limit))
        code, stdout, err = run.finish()
        assert code == 1, (limit, err)
        assert "Traceback" not in err and "Exception" not in err, err
        [line] = [line for line in err.splitlines() if line.startswith("error:")]
        assert "File too large" in line and "the partial file was removed" in line, line
        assert "error" in stdout  # the summary table's status row
        _assert_left_files_readable(out)
        assert not list(out.glob("*.h5")) and not list(out.glob("*.partial"))  # robctl removes them


@pytest.mark.slow  # robctl subprocesses
def test_write_failure_stops_the_remaining_controllers(robctl, write_spec, tmp_path):
    """The first controller's file cannot be written: the others are not started, and robctl says so."""
    spec = small_spec(
        controllers=[
            {"kind": "computed_torque", "kp": 400, "kd": 40, "label": "a"},
            {"kind": "pd", "kp": 400, "kd": 40, "label": "b"},
        ]
    )
    del spec["controller"]
    out = tmp_path / "out"
    run = robctl("run", write_spec(spec), "--out", out, "--json", preexec_fn=_file_size_limit(4096))
    code, stdout, err = run.finish()
    assert code == 1 and "Traceback" not in err, err
    data = json.loads(stdout)
    assert [r["status"] for r in data["runs"]] == ["error"] and data["runs"][0]["file"] is None
    assert "File too large" in data["runs"][0]["reason"] and data["not_run"] == ["b"]
    assert "not run (stopped after the failed write): b" in err
    assert not list(out.iterdir())


@pytest.mark.slow  # robctl subprocesses
def test_compare_spec_reports_a_write_failure(robctl, write_spec, tmp_path):
    spec = small_spec(
        controllers=[{"kind": "computed_torque", "kp": 400, "kd": 40}, {"kind": "pd", "kp": 400, "kd": 40}]
    )
    del spec["controller"]
    run = robctl("compare", write_spec(spec), "--out", tmp_path / "out", preexec_fn=_file_size_limit(4096))
    code, _, err = run.finish()
    assert code == 1 and "Traceback" not in err, err
    [line] = [line for line in err.splitlines() if line.strip()]
    assert line.startswith("error: cannot create run file") and "File too large" in line


def test_unwritable_output_directory_is_bad_input(cli, write_spec, tmp_path):
    """--out under a regular file: exit 2, one line naming --out."""
    blocker = tmp_path / "file"
    blocker.write_text("")
    result = cli("run", write_spec(small_spec()), "--out", blocker / "runs")
    assert result.exit_code == 2, result.stderr
    assert "--out" in result.stderr and "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 2 and lines[0].startswith("reading ") and "--out" in lines[1]  # the first line, the error


# -- lost tracking -----------------------------------------------------------------------


def test_lost_tracking_ends_the_run_as_diverged(cli, write_spec, tmp_path):
    """No torque: the arm falls; ‖e‖ passes max_error (default π rad) long before ‖q̇‖ passes its limit."""
    spec = small_spec(
        controller={"kind": "pd", "kp": 1e-9, "kd": 0.0},
        trajectory={"kind": "constant", "position": [1.5, 0.0], "duration": 10.0},
    )
    result = cli("run", write_spec(spec), "--out", tmp_path, "--json")
    assert result.exit_code == 1, result.stderr
    [run] = json.loads(result.stdout)["runs"]
    assert run["status"] == "diverged" and run["reason"].startswith("lost tracking")
    assert "simulation.max_error = 3.14159 rad" in run["reason"]
    with h5py.File(run["file"]) as f:
        rows = f["time"].shape[0]
        e = np.linalg.norm(f["q_des"][()] - f["q"][()], axis=1)
        assert 0 < rows < 10_000 and f.attrs["diverged_at_s"] == pytest.approx(rows * 1e-3)
        assert e.max() <= np.pi < e.max() + 0.1  # the last logged row is within the limit, just
        assert np.max(np.abs(f["dq"][()])) < 1e3


def test_non_finite_state_is_lost_tracking(write_spec, tmp_path):
    """A NaN command makes the state non-finite: diverged, 'lost tracking (non-finite state)'."""
    exp = build_experiment(load_spec(write_spec(small_spec())))
    result = run_controller(exp, _NaNAt(exp.spec.controller, exp.controller_context()), tmp_path / "run.h5")
    assert result.status == "diverged" and result.reason == "lost tracking (non-finite state)"
    assert result.summary["diverged_at_s"] == pytest.approx(0.101)


def test_max_error_null_disables_the_check(write_spec, tmp_path):
    spec = small_spec(
        controller={"kind": "pd", "kp": 1e-9, "kd": 0.0},
        trajectory={"kind": "constant", "position": [1.5, 0.0], "duration": 3.0},
        simulation={"max_error": None},
    )
    [result] = run_loaded(load_spec(write_spec(spec)), out_dir=tmp_path)
    assert result.status == "ok" and result.summary["max_error_rad"] > np.pi


class _NaNAt(Controller):
    """Zero torque, then NaN from t = 0.1 s."""

    def compute(self, t, meas, ref):
        self.command[:] = np.nan if t >= 0.1 else 0.0


# -- partial results ----------------------------------------------------------------------


@pytest.mark.slow  # robctl subprocesses
def test_show_on_a_live_partial_says_it_is_being_written(robctl, write_spec, tmp_path):
    out = tmp_path / "out"
    run = robctl("run", write_spec(long_spec()), "--out", out)
    run.wait_for("%")
    [partial] = out.glob("*.h5.partial")
    show = subprocess.run(
        [sys.executable, "-m", "robctl", "show", str(partial)],
        capture_output=True,
        text=True,
        check=False,
        timeout=DEADLINE_S,
        env={**os.environ, "COLUMNS": "200"},
    )
    run.proc.send_signal(signal.SIGINT)
    code, _, err = run.finish()
    assert code == 1, err
    assert show.returncode == 2, show.stderr
    assert "still being written by a running robctl" in show.stderr and "Traceback" not in show.stderr
    assert len(show.stderr.strip().splitlines()) == 1


@pytest.mark.slow  # robctl subprocesses
def test_show_on_a_killed_runs_partial(robctl, write_spec, tmp_path, cli):
    """SIGKILL leaves a partial marked running: show reads it and says what happened (exit 1)."""
    out = tmp_path / "out"
    run = robctl("run", write_spec(long_spec()), "--out", out)
    run.wait_for("%")
    run.proc.kill()
    run.finish()
    [partial] = out.glob("*.h5.partial")
    result = cli("show", partial)
    assert result.exit_code == 1 and "killed" in result.stderr and "Traceback" not in result.stderr


def test_plot_marks_incomplete_runs(write_spec, tmp_path):
    from robctl.plots import load_for_plot, run_label, tracking_error_figure

    spec = small_spec(
        controller={"kind": "pd", "kp": 1e-9, "kd": 0.0},
        trajectory={"kind": "constant", "position": [1.5, 0.0], "duration": 3.0},
        simulation={"max_error": 0.5},
    )
    [falls] = run_loaded(load_spec(write_spec(spec)), out_dir=tmp_path)
    [tracks] = run_loaded(load_spec(write_spec(small_spec(), "ok.yaml")), out_dir=tmp_path)
    runs = [load_for_plot(falls.path), load_for_plot(tracks.path)]
    names = [run_label(r, n) for r, n in zip(runs, ["pd", "computed_torque"])]
    assert names == [f"pd (diverged at {falls.summary['diverged_at_s']:.3g} s)", "computed_torque"]
    fig = tracking_error_figure(runs, names)
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert legend == names


@pytest.mark.parametrize("damage", ["attr:status", "attr:controller", "dataset:q", "dataset:time", "rows:q"])
def test_malformed_run_file_is_refused_cleanly(write_spec, tmp_path, cli, damage):
    """A robctl-like file with an attribute or dataset removed (or cut short): exit 2 and one line, for show,
    plot and compare."""
    [a, b] = run_loaded(
        load_spec(
            write_spec(
                small_spec(
                    controllers=[{"kind": "computed_torque", "kp": 400, "kd": 40}, {"kind": "pd", "kp": 400, "kd": 40}],
                    controller=None,
                )
            )
        ),
        out_dir=tmp_path,
    )
    what, name = damage.split(":")
    with h5py.File(a.path, "r+") as f:
        if what == "attr":
            del f.attrs[name]
        elif what == "dataset":
            del f[name]
        else:
            f[name].resize(10, axis=0)
    commands = [("plot", a.path, "--out", tmp_path / "plots")]
    if what == "attr":  # show and compare read the attributes and the summary only
        commands += [("show", a.path), ("compare", a.path, b.path)]
    for command in commands:
        result = cli(*command)
        assert result.exit_code == 2, (command, result.stderr, result.stdout)
        assert "malformed robctl run file" in result.stderr and "Traceback" not in result.stderr
        assert len(result.stderr.strip().splitlines()) == 1, result.stderr
