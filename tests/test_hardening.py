"""Hardening: atomic writers, locked campaign directories, terminal safety, bounded run-file readers, early caps.

Faults use real processes where a regression would hang or exhaust memory
(a FIFO, an external link, a 2²⁸-row dataset), each bounded in time; a full
disk is RLIMIT_FSIZE in a subprocess (the write fails with EFBIG like a
full disk's ENOSPC: the same path through robctl).
"""

from __future__ import annotations

import html.parser
import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml

from robctl.atomic import OutputWriteError, atomic_write, atomic_write_text, check_output_file
from robctl.campaign.store import LOCK_FILE, lock_campaign
from robctl.errors import SpecError
from robctl.limits import format_size
from robctl.runner import run_loaded
from robctl.spec import spec_from_data
from robctl.text import escape_control
from tests.helpers import PRIOR, ROOT, small_spec, synthetic_csv, wait_for

TIMEOUT_S = 120  # generous on a shared machine; a hang is what this guards against
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg", "COLUMNS": "200"}
ENV.pop("ROBCTL_DEBUG", None)


def robctl_process(*args, cwd: Path, preexec=None, timeout: float = TIMEOUT_S) -> subprocess.CompletedProcess:
    """``python -m robctl ARGS`` in a subprocess, with a timeout."""
    return subprocess.run(
        [sys.executable, "-m", "robctl", *map(str, args)],
        cwd=cwd,
        env=ENV,
        capture_output=True,
        text=True,
        timeout=timeout,
        preexec_fn=preexec,
        check=False,
    )


def file_size_limit(limit: int):
    def apply() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # the write fails with EFBIG instead of killing

    return apply


def one_screen(result, code: int, *names: str) -> None:
    err = result.stderr
    assert result.returncode == code, (result.returncode, err, result.stdout)
    assert "Traceback" not in err + result.stdout and 0 < len(err.splitlines()) <= 12, err
    for name in names:
        assert name in err, (name, err)


@pytest.fixture(scope="module")
def run_file(tmp_path_factory) -> Path:
    """A short planar2 run."""
    folder = tmp_path_factory.mktemp("runs")
    (result,) = run_loaded(spec_from_data(small_spec(), None, "<input>", None), out_dir=folder)
    assert result.status == "ok"
    return result.path


def copy_run(run_file: Path, tmp_path: Path, name: str = "run.h5") -> Path:
    target = tmp_path / name
    shutil.copy(run_file, target)
    return target


# -- atomic writers ----------------------------------------------------------------------------------


def test_atomic_write_replaces_only_on_success(tmp_path):
    path = tmp_path / "r.html"
    path.write_text("old")
    with pytest.raises(OutputWriteError, match="r.html"):
        with atomic_write(path, "report") as tmp:
            tmp.write_text("half")
            raise OSError(28, "No space left on device")
    assert path.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["r.html"]
    atomic_write_text(path, "new", "report")
    assert path.read_text() == "new" and sorted(p.name for p in tmp_path.iterdir()) == ["r.html"]
    assert (path.stat().st_mode & 0o777) == 0o666 & ~_umask()  # as an ordinary open() creates it


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@pytest.mark.parametrize("kind", ["fifo", "directory"])
def test_a_non_regular_output_is_refused_even_with_force(kind, tmp_path):
    path = tmp_path / "out.html"
    os.mkfifo(path) if kind == "fifo" else path.mkdir()
    for force in (False, True):
        with pytest.raises(SpecError, match="--out") as err:
            check_output_file(path, "--out", force)
        assert str(path) in str(err.value)


@pytest.mark.slow
def test_report_and_identify_to_a_fifo_are_refused_not_hung(run_file, tmp_path):
    fifo = tmp_path / "out.fifo"
    os.mkfifo(fifo)  # nobody reads: opening it to write would block forever
    one_screen(robctl_process("report", run_file, "--out", fifo, "--force", cwd=tmp_path), 2, "out.fifo", "FIFO")
    data = synthetic_csv(tmp_path / "d.csv", 1.0, rows=400)
    one_screen(
        robctl_process("identify", data, "--robot", "planar2", "--out", fifo, "--force", cwd=tmp_path),
        2,
        "out.fifo",
        "FIFO",
    )


@pytest.mark.slow
def test_full_disk_during_report_plot_and_identify_leaves_nothing_under_the_name(run_file, tmp_path):
    """RLIMIT_FSIZE below each output's size: exit 1 naming the file; no file, no temporary left."""
    before = set(os.listdir(tmp_path))
    report = robctl_process(
        "report", run_file, "--out", tmp_path / "r.html", cwd=tmp_path, preexec=file_size_limit(8192)
    )
    one_screen(report, 1, "r.html")
    plots = tmp_path / "plots"
    plots.mkdir()
    plot = robctl_process("plot", run_file, "--out", plots, cwd=tmp_path, preexec=file_size_limit(4096))
    one_screen(plot, 1, ".png")
    assert list(plots.iterdir()) == []
    data = synthetic_csv(tmp_path / "d.csv", 1.0, rows=400)
    prior = tmp_path / "prior.yaml"
    prior.write_text(yaml.safe_dump(PRIOR))
    before = set(os.listdir(tmp_path))
    identify = robctl_process(
        "identify",
        data,
        "--robot",
        "planar2",
        "--structure",
        prior,
        "--out",
        tmp_path / "set.yaml",
        cwd=tmp_path,
        preexec=file_size_limit(256),
    )
    one_screen(identify, 1, "set.yaml")
    assert set(os.listdir(tmp_path)) == before and not (tmp_path / "r.html").exists()


@pytest.mark.slow
def test_full_disk_on_campaign_json_is_exit_1_and_keeps_the_old_file(cli, write_spec, tmp_path):
    spec = write_spec(_campaign_spec())
    first = cli("run", spec, "--out", tmp_path, "--samples", "2", "--json")
    assert first.exit_code == 0, first.stderr
    directory = Path(json.loads(first.stdout)["campaign"]).parent
    stored = (directory / "campaign.json").read_bytes()
    resumed = robctl_process(
        "run", spec, "--out", tmp_path, "--resume", directory, cwd=tmp_path, preexec=file_size_limit(len(stored) // 2)
    )  # nothing to rerun: only campaign.json
    one_screen(resumed, 1, "campaign.json", "previous one is kept")
    assert (directory / "campaign.json").read_bytes() == stored
    assert sorted(p.name for p in directory.iterdir()) == ["campaign.json", "runs"]


# -- the campaign lock ---------------------------------------------------------------------------------


def _campaign_spec(duration: float = 0.3, **overrides) -> dict:
    spec = small_spec(sensors={"dt": 0.001, "position_noise": 1e-4}, **overrides)
    spec["trajectory"]["duration"] = duration
    return spec


def test_the_lock_refuses_a_second_holder_naming_the_pid_and_is_removed(tmp_path):
    with lock_campaign(tmp_path) as path:
        assert path.read_text().strip() == str(os.getpid())
        with pytest.raises(SpecError, match=rf"PID {os.getpid()}") as err:
            with lock_campaign(tmp_path):
                pass
        assert err.value.path == "--resume"
    assert not (tmp_path / LOCK_FILE).exists()
    with lock_campaign(tmp_path):  # free again
        pass


def _resume(spec: Path, out: Path, directory: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "robctl", "run", str(spec), "--out", str(out), "--resume", str(directory)],
        cwd=out,
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _locked_by(directory: Path, proc: subprocess.Popen) -> bool:
    try:
        return (directory / LOCK_FILE).read_text().strip() == str(proc.pid)
    except OSError:
        return False


def _campaign_to_resume(cli, write_spec, tmp_path) -> tuple[Path, Path, list[str]]:
    """A finished 3-run campaign whose run files are then removed (a resume reruns them all)."""
    spec = write_spec(_campaign_spec(duration=1.0))
    first = cli("run", spec, "--out", tmp_path, "--samples", "3", "--json")
    assert first.exit_code == 0, first.stderr
    directory = Path(json.loads(first.stdout)["campaign"]).parent
    names = sorted(p.name for p in (directory / "runs").glob("*.h5"))
    assert len(names) == 3
    for name in names:
        (directory / "runs" / name).unlink()
    return spec, directory, names


@pytest.mark.slow
def test_two_concurrent_resumes_the_second_is_refused_and_one_file_per_run(cli, write_spec, tmp_path):
    spec, directory, names = _campaign_to_resume(cli, write_spec, tmp_path)
    first = _resume(spec, tmp_path, directory)
    try:
        wait_for(lambda: _locked_by(directory, first), "the first resume's lock", first)
        os.kill(first.pid, signal.SIGSTOP)  # hold the lock for as long as the second needs
        try:
            second = robctl_process("run", spec, "--out", tmp_path, "--resume", directory, cwd=tmp_path)
        finally:
            os.kill(first.pid, signal.SIGCONT)
        one_screen(second, 2, "--resume", f"PID {first.pid}")
        _, err = first.communicate(timeout=TIMEOUT_S)
        assert first.returncode == 0, err
    finally:
        first.kill()
        first.wait()
    assert sorted(p.name for p in (directory / "runs").iterdir()) == names  # no -1 duplicate, no .partial
    records = json.loads((directory / "campaign.json").read_text())["runs"]
    assert [r["status"] for r in records] == ["ok"] * 3
    assert not (directory / LOCK_FILE).exists()


@pytest.mark.slow
def test_a_sigkilled_holders_lock_is_taken_over(cli, write_spec, tmp_path):
    spec, directory, names = _campaign_to_resume(cli, write_spec, tmp_path)
    holder = _resume(spec, tmp_path, directory)
    try:
        wait_for(lambda: _locked_by(directory, holder), "the holder's lock", holder)
        holder.send_signal(signal.SIGKILL)
        holder.wait(timeout=TIMEOUT_S)
    finally:
        holder.kill()
        holder.wait()
    assert (directory / LOCK_FILE).read_text().strip() == str(holder.pid)  # left behind, but not held
    again = robctl_process("run", spec, "--out", tmp_path, "--resume", directory, cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    assert sorted(p.name for p in (directory / "runs").iterdir()) == names
    assert not (directory / LOCK_FILE).exists()


def test_a_resume_that_adds_a_controller_is_refused(cli, write_spec, tmp_path):
    one = _campaign_spec(controllers=[{"kind": "pd", "kp": 400, "kd": 40}])
    del one["controller"]
    first = cli("run", write_spec(one), "--out", tmp_path, "--samples", "2", "--json")
    assert first.exit_code == 0, first.stderr
    directory = Path(json.loads(first.stdout)["campaign"]).parent
    stored = (directory / "campaign.json").read_bytes()
    two = dict(one, controllers=[*one["controllers"], {"kind": "computed_torque", "kp": 400, "kd": 40}])
    result = cli("run", write_spec(two, "two.yaml"), "--out", tmp_path, "--resume", directory)
    assert result.exit_code == 2, result.stderr
    assert "refusing to resume" in result.stderr and "controllers" in result.stderr, result.stderr
    assert (directory / "campaign.json").read_bytes() == stored and len(list(directory.glob("runs/*"))) == 2


# -- terminal safety ---------------------------------------------------------------------------------

HOSTILE = "\x1b]0;owned\x07\x1b[2J\x9b31m"


def test_escape_control_shows_what_a_terminal_would_obey():
    assert escape_control("a\x1b[2Jb\x00\x7f\u202e\ud800\nc\td") == "a\\x1b[2Jb\\x00\\x7f\\u202e\\ud800\nc\td"
    assert escape_control(escape_control(HOSTILE)) == escape_control(HOSTILE)


def test_show_escapes_attributes_from_the_file(cli, run_file, tmp_path):
    path = copy_run(run_file, tmp_path)
    with h5py.File(path, "r+") as f:
        f.attrs["spec_name"] = "name" + HOSTILE
        f.attrs["controller"] = "ctl" + HOSTILE
        f["summary"].attrs["status"] = "ok" + HOSTILE
    result = cli("show", path)
    assert result.exit_code == 0, result.stderr
    out = result.stdout + result.stderr
    assert "\x1b" not in out and "\x07" not in out and "\x9b" not in out
    assert "\\x1b]0;owned\\x07" in result.stdout and "\\x9b" in result.stdout


def test_messages_escape_paths(cli, tmp_path):
    result = cli("show", tmp_path / "x\x1b[2J.h5")
    assert result.exit_code == 2 and "\x1b" not in result.stderr + result.stdout


@pytest.mark.parametrize("label", ["a\x00b", "a\x1b[2Jb", "tab\there", "a\ud800"])
def test_a_label_with_control_characters_is_refused_at_validation(cli, write_spec, label):
    spec = small_spec()
    spec["controller"]["label"] = label
    text = yaml.safe_dump(spec, sort_keys=False, allow_unicode=False)  # "\ud800" written as a YAML escape
    result = cli("validate", write_spec(text))
    assert result.exit_code == 2, result.stderr
    assert "controller.label" in result.stderr, result.stderr
    assert ("control characters" if "\ud800" not in label else "lone surrogate") in result.stderr, result.stderr
    assert "\x1b" not in result.stderr and "\x00" not in result.stderr


def test_a_lone_surrogate_anywhere_in_a_spec_is_refused(cli, write_spec):
    text = yaml.safe_dump(small_spec(), sort_keys=False) + 'description: "x\\udc00"\n'
    result = cli("validate", write_spec(text))
    assert result.exit_code == 2 and "lone surrogate" in result.stderr and "spec.yaml:" in result.stderr
    result = cli("validate", write_spec(small_spec(), "ok.yaml"), "--set", 'description="\\ud800"')
    assert result.exit_code == 2 and "lone surrogate" in result.stderr


class _Elements(html.parser.HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.tags: list[tuple[str, dict]] = []
        self.text: list[str] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))

    def handle_data(self, data):
        self.text.append(data)


def test_the_html_report_shows_hostile_strings_as_text(cli, tmp_path):
    label, attribute = "<script>alert(1)</script>", '"><img src=x onerror=alert(1)>'
    spec = small_spec(description=attribute)
    spec["controller"]["label"] = label
    (result,) = run_loaded(spec_from_data(spec, None, "<input>", None), out_dir=tmp_path)
    with h5py.File(result.path, "r+") as f:
        f.attrs["robot"] = attribute
        f["plant"].attrs["note"] = attribute
    out = tmp_path / "r.html"
    done = cli("report", result.path, "--out", out)
    assert done.exit_code == 0, done.stderr
    parser = _Elements()
    parser.feed(out.read_text())
    assert not [t for t, _ in parser.tags if t == "script"]
    assert not [a for t, a in parser.tags if "onerror" in a]
    assert all(a.get("src", "").startswith("data:image/png") for t, a in parser.tags if t == "img")
    text = "".join(parser.text)
    assert label in text and attribute in text


# -- run files: links, virtual datasets, declared sizes, shapes, spec_yaml --------------------------------

ROOT_ATTRS = {
    "robctl_version": "0.1",
    "layout_version": 2,
    "status": "ok",
    "complete": True,
    "controller": "pd",
    "n_joints": 2,
}


def bare_run_file(path: Path, **attrs) -> h5py.File:
    f = h5py.File(path, "w")
    for key, value in {**ROOT_ATTRS, **attrs}.items():
        f.attrs[key] = value
    return f


def measured(args, cwd: Path, timeout: float = TIMEOUT_S) -> tuple[subprocess.CompletedProcess, float, int]:
    """``robctl ARGS`` in a subprocess: the result, its wall time (s) and its peak memory (bytes)."""
    script = (
        "import resource, subprocess, sys, json\n"
        "r = subprocess.run(sys.argv[1:], capture_output=True, text=True)\n"
        "peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024\n"
        "print(json.dumps([r.returncode, r.stdout, r.stderr, peak]))\n"
    )
    start = time.monotonic()
    done = subprocess.run(
        [sys.executable, "-c", script, sys.executable, "-m", "robctl", *map(str, args)],
        cwd=cwd,
        env=ENV,
        capture_output=True,
        text=True,
        timeout=timeout,
        check=True,
    )
    code, out, err, peak = json.loads(done.stdout)
    return subprocess.CompletedProcess(args, code, out, err), time.monotonic() - start, peak


@pytest.mark.slow
@pytest.mark.parametrize("command", ["show", "report"])
def test_an_external_link_to_a_fifo_is_refused_not_followed(command, tmp_path):
    os.mkfifo(tmp_path / "pipe")
    with bare_run_file(tmp_path / "run.h5") as f:
        f["time"] = h5py.ExternalLink(str(tmp_path / "pipe"), "/time")
    args = [command, tmp_path / "run.h5"] + (["--out", tmp_path / "r.html"] if command == "report" else [])
    one_screen(robctl_process(*args, cwd=tmp_path, timeout=60), 2, "run.h5", "external link")


def test_a_virtual_dataset_is_refused(cli, tmp_path):
    with h5py.File(tmp_path / "source.h5", "w") as src:
        src["x"] = np.zeros(10)
    layout = h5py.VirtualLayout(shape=(10,), dtype="f8")
    layout[:] = h5py.VirtualSource(str(tmp_path / "source.h5"), "x", shape=(10,))
    with bare_run_file(tmp_path / "run.h5") as f:
        f.create_virtual_dataset("time", layout)
    result = cli("show", tmp_path / "run.h5")
    assert result.exit_code == 2 and "virtual dataset" in result.stderr, result.stderr


@pytest.mark.slow
@pytest.mark.parametrize("command", ["show", "report", "plot"])
def test_huge_declared_datasets_are_refused_fast_and_small(command, tmp_path):
    """A file of a few hundred kB declaring 2^28-row chunked datasets never written: exit 2, < 10 s, < 1 GB."""
    rows = 2**28
    with bare_run_file(tmp_path / "run.h5") as f:
        f.create_dataset("time", shape=(rows,), dtype="f8", chunks=(4096,))
        for name in ("q", "dq", "tau"):
            f.create_dataset(name, shape=(rows, 2), dtype="f8", chunks=(4096, 2))
    assert (tmp_path / "run.h5").stat().st_size < 200_000
    args = {
        "show": ["show", tmp_path / "run.h5"],
        "report": ["report", tmp_path / "run.h5", "--out", "r.html"],
        "plot": ["plot", tmp_path / "run.h5", "--out", "plots"],
    }[command]
    result, wall, peak = measured(args, tmp_path)
    one_screen(result, 2, "run.h5", "declare")
    assert wall < 10 and peak < 2**30, (wall, peak)


def test_a_huge_n_joints_is_refused(cli, run_file, tmp_path):
    path = copy_run(run_file, tmp_path)
    with h5py.File(path, "r+") as f:
        f.attrs["n_joints"] = 10**12
    for args in (["show", path], ["report", path, "--out", tmp_path / "r.html"]):
        result = cli(*args)
        assert result.exit_code == 2 and "n_joints" in result.stderr, result.stderr


@pytest.mark.parametrize(
    ("damage", "names"),
    [
        (
            lambda f: (
                f.__delitem__("q"),
                f.create_dataset("q", data=np.array([["a", "b"]] * len(f["time"]), dtype="S1")),
            ),
            ("/q", "dtype"),
        ),
        (
            lambda f: (f.__delitem__("tau"), f.create_dataset("tau", data=np.zeros((len(f["time"]), 3)))),
            ("/tau", "n_joints = 2"),
        ),
        (
            lambda f: f["uncertainty"].attrs.__setitem__("generators_shape", np.array([1000, 1000])),
            ("uncertainty", "generators_shape"),
        ),
        (lambda f: f["uncertainty"].attrs.__setitem__("generators_shape", np.array([-1, 3])), ("generators_shape",)),
    ],
)
def test_wrong_shapes_and_dtypes_are_exit_2_naming_the_key(cli, run_file, tmp_path, damage, names):
    path = copy_run(run_file, tmp_path)
    with h5py.File(path, "r+") as f:
        assert "generators_shape" in f["uncertainty"].attrs
        damage(f)
    for args in (["show", path], ["report", path, "--out", tmp_path / "r.html", "--force"]):
        result = cli(*args)
        assert result.exit_code == 2, (args, result.stderr)
        assert "Traceback" not in result.stderr and all(n in result.stderr for n in names), result.stderr


@pytest.mark.slow
def test_an_alias_bomb_in_spec_yaml_is_refused(run_file, tmp_path):
    from tests.helpers import alias_bomb

    path = copy_run(run_file, tmp_path)
    with h5py.File(path, "r+") as f:
        f.attrs["spec_yaml"] = alias_bomb()
    result, wall, peak = measured(["report", path, "--out", tmp_path / "r.html"], tmp_path)
    one_screen(result, 2, "run.h5", "spec_yaml", "aliases expanded")
    assert wall < 30 and peak < 2**30, (wall, peak)


def test_a_deep_spec_yaml_is_refused(cli, run_file, tmp_path):
    path = copy_run(run_file, tmp_path)
    with h5py.File(path, "r+") as f:
        f.attrs["spec_yaml"] = "a: " + "[" * 5000 + "]" * 5000 + "\n"
    result = cli("report", path, "--out", tmp_path / "r.html")
    assert result.exit_code == 2 and "spec_yaml" in result.stderr and "nested deeper" in result.stderr


def test_a_truncated_run_file_is_not_called_busy(cli, run_file, tmp_path):
    path = tmp_path / "run.h5"
    path.write_bytes(run_file.read_bytes()[:5000])
    result = cli("show", path)
    assert result.exit_code == 2 and "still being written" not in result.stderr, result.stderr
    assert "truncated" in result.stderr


def test_a_killed_runs_partial_reads_as_interrupted_in_report(cli, run_file, tmp_path):
    path = copy_run(run_file, tmp_path, "run.h5.partial")
    with h5py.File(path, "r+") as f:
        f.attrs["status"] = "running"
        f.attrs["complete"] = False
    out = tmp_path / "r.html"
    assert cli("report", path, "--out", out).exit_code == 0
    page = out.read_text()
    assert ">running<" not in page and "interrupted" in page


def test_a_deep_or_fifo_campaign_json_is_refused(cli, tmp_path):
    deep = tmp_path / "deep"
    deep.mkdir()
    (deep / "campaign.json").write_text("[" * 100_000 + "]" * 100_000)
    result = cli("report", deep, "--out", tmp_path / "r.html")
    assert result.exit_code == 2 and "nested too deep" in result.stderr and "Traceback" not in result.stderr


@pytest.mark.slow
def test_a_fifo_campaign_json_is_refused_not_hung(write_spec, tmp_path):
    directory = tmp_path / "c"
    directory.mkdir()
    os.mkfifo(directory / "campaign.json")
    one_screen(
        robctl_process("report", directory, "--out", tmp_path / "r.html", cwd=tmp_path, timeout=60),
        2,
        "campaign.json",
        "FIFO",
    )
    spec = write_spec(_campaign_spec())
    one_screen(
        robctl_process("run", spec, "--out", tmp_path, "--resume", directory, cwd=tmp_path, timeout=60),
        2,
        "campaign.json",
        "FIFO",
    )


# -- caps before anything is built -------------------------------------------------------------------------


def _must_not_build(*_, **__):
    raise AssertionError("built something before the cap was checked")


def test_a_billion_samples_are_refused_before_any_plant(cli, write_spec, monkeypatch):
    import robctl.campaign.plan as plan

    monkeypatch.setattr(plan, "load_robot", _must_not_build)
    monkeypatch.setattr(plan, "build_experiment", _must_not_build)
    result = cli("run", write_spec(small_spec()), "--samples", "1000000000")
    assert result.exit_code == 2 and "--samples" in result.stderr and "100000" in result.stderr, result.stderr


def test_a_huge_sweep_is_refused_without_its_combinations(cli, write_spec, tmp_path, monkeypatch):
    import robctl.campaign.plan as plan

    monkeypatch.setattr(plan, "expand_sweeps", _must_not_build)
    monkeypatch.setattr(plan, "load_robot", _must_not_build)
    values = ",".join(str(i + 1) for i in range(1000))
    result = cli(
        "run",
        write_spec(small_spec()),
        "--out",
        tmp_path,
        "--sweep",
        f"controller.kp={values}",
        "--sweep",
        f"controller.kd={values}",
        "--sweep",
        f"controller.label={values}",
    )
    assert result.exit_code == 2 and "--sweep" in result.stderr and "1000000000" in result.stderr, result.stderr


def test_the_velocity_window_counts_in_the_memory_estimate(cli, write_spec):
    spec = small_spec(sensors={"velocity": {"kind": "moving_average", "window": 10**9}})
    result = cli("validate", write_spec(spec))
    assert result.exit_code == 2, result.stderr
    assert "sensors.velocity.window" in result.stderr and "14.9 GiB" in result.stderr, result.stderr


def test_memory_sizes_print_as_real_sizes(cli, write_spec):
    assert format_size(512) == "512 B" and format_size(3 * 2**30) == "3 GiB" and format_size(2**72) == "4 ZiB"
    result = cli("validate", write_spec(small_spec(simulation={"duration": 1e300})))
    assert result.exit_code == 2 and "e+09 TiB" not in result.stderr and "iB of memory" in result.stderr
