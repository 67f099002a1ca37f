"""Hostile input, second sweep: every input file opened one way, URDF structure, signals, fd limits.

Each case ends with exit 2 (bad input) or 1 (a fault) and one line naming
the file and key. Cases where a hang is possible (FIFOs, devices, signals,
``ulimit``) run robctl in a real subprocess with a timeout.
"""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from robctl.paths import DEFAULT_MAX_CSV_ROWS, INPUT_LIMITS, MAX_CSV_ROWS_ENV
from tests.helpers import PRIOR, ROOT, small_spec, synthetic_csv

TIMEOUT_S = 60.0
"""Subprocess deadline (the promise is 10 s; the margin is for a loaded CI machine, the check is the exit)."""


def _env(**extra: str) -> dict[str, str]:
    return dict(os.environ, PYTHONPATH=str(ROOT), COLUMNS="200", MPLBACKEND="Agg", **extra)


def _robctl(
    *args, env: dict[str, str] | None = None, limit_files: int | None = None, timeout: float = TIMEOUT_S
) -> subprocess.CompletedProcess:
    """``robctl ARGS`` in a subprocess (open-file limit set if asked), within `timeout`."""

    def limit() -> None:
        if limit_files is not None:
            resource.setrlimit(resource.RLIMIT_NOFILE, (limit_files, limit_files))

    return subprocess.run(
        [sys.executable, "-m", "robctl", *map(str, args)],
        cwd=ROOT,
        env=env or _env(),
        capture_output=True,
        text=True,
        timeout=timeout,
        preexec_fn=limit,
    )


def _one_line(stderr: str) -> str:
    """The one error line of ``stderr`` (validate's "not checked: …" note on the stages it skipped aside)."""
    lines = [line for line in stderr.splitlines() if line.strip() and not line.startswith("not checked:")]
    assert "Traceback" not in stderr, stderr
    assert len(lines) == 1, stderr
    return lines[0]


def _refused(cli, *args) -> str:
    """In process: ``robctl ARGS`` exits 2 with one line; the line."""
    result = cli(*args)
    assert result.exit_code == 2, (result.exit_code, result.stderr)
    return _one_line(result.stderr)


@pytest.fixture
def good_csv(tmp_path) -> Path:
    return synthetic_csv(tmp_path / "good.csv", 1.0, rows=400)


@pytest.fixture
def payload_prior(tmp_path) -> Path:
    """A one-generator structure (the payload), so that a fit of good.csv takes milliseconds."""
    path = tmp_path / "prior.yaml"
    path.write_text(yaml.safe_dump(PRIOR))
    return path


# -- one table of input limits -------------------------------------------------------


def test_every_input_kind_has_one_cap_and_the_readers_use_the_table():
    from robctl.campaign.store import MAX_CAMPAIGN_BYTES
    from robctl.runlog import MAX_RUN_FILE_BYTES
    from robctl.urdf import MAX_URDF_BYTES
    from robctl.yamlio import MAX_YAML_BYTES

    kinds = {"spec", "yaml", "uncertainty", "bag metadata", "urdf", "trajectory", "csv", "campaign", "run", "bag file"}
    assert kinds <= set(INPUT_LIMITS)
    assert (MAX_YAML_BYTES, MAX_URDF_BYTES, MAX_CAMPAIGN_BYTES, MAX_RUN_FILE_BYTES) == tuple(
        INPUT_LIMITS[k].max_bytes for k in ("yaml", "urdf", "campaign", "run")
    )
    assert INPUT_LIMITS["csv"].max_rows == DEFAULT_MAX_CSV_ROWS < 10_000_000


# -- identification CSVs -------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("case", ["fifo", "dev-zero", "validate-dev-zero", "validate-fifo"])
def test_a_fifo_or_device_as_identification_data_is_refused_without_blocking(case, tmp_path, good_csv):
    fifo = tmp_path / "fifo.csv"
    os.mkfifo(fifo)
    args = {
        "fifo": [fifo],
        "dev-zero": ["/dev/zero"],
        "validate-dev-zero": [good_csv, "--validate", "/dev/zero"],
        "validate-fifo": [good_csv, "--validate", fifo],
    }[case]
    start = time.monotonic()
    result = _robctl("identify", *args, "--robot", "planar2")
    assert time.monotonic() - start < TIMEOUT_S
    assert result.returncode == 2, result.stderr
    line = _one_line(result.stderr)
    named = "/dev/zero" if "zero" in case else "fifo.csv"
    assert named in line and "not a regular file" in line, line


def test_a_csv_past_the_row_cap_is_refused_before_parsing_naming_the_cap(cli, tmp_path):
    """5 000 002 lines (50 MB): refused from the line count, never parsed into GBs."""
    path = tmp_path / "long.csv"
    with path.open("wb") as stream:
        stream.write(b"t,q1,q2,tau1,tau2\n")
        block = b"0,0,0,0,0\n" * 100_000
        for _ in range((DEFAULT_MAX_CSV_ROWS + 1) // 100_000 + 1):
            stream.write(block)
    start = time.monotonic()
    line = _refused(cli, "identify", path, "--robot", "planar2")
    assert time.monotonic() - start < 10
    assert "long.csv" in line and f"{DEFAULT_MAX_CSV_ROWS:,}" in line and MAX_CSV_ROWS_ENV in line, line


def test_the_row_cap_is_raised_or_lowered_by_its_environment_variable(cli, good_csv, payload_prior, monkeypatch):
    monkeypatch.setenv(MAX_CSV_ROWS_ENV, "100")
    line = _refused(cli, "identify", good_csv, "--robot", "planar2")
    assert "good.csv" in line and "more than the 100 rows" in line, line
    monkeypatch.setenv(MAX_CSV_ROWS_ENV, "1e6")
    fit = cli("identify", good_csv, "--robot", "planar2", "--structure", payload_prior, "--test-end", "0", "--json")
    assert fit.exit_code == 0, fit.stderr
    monkeypatch.setenv(MAX_CSV_ROWS_ENV, "many")
    assert MAX_CSV_ROWS_ENV in _refused(cli, "identify", good_csv, "--robot", "planar2")


def test_a_csv_with_a_byte_order_mark_reads_like_one_without(cli, good_csv, payload_prior, tmp_path):
    bom = tmp_path / "bom.csv"
    bom.write_bytes(b"\xef\xbb\xbf" + good_csv.read_bytes())
    options = ("--robot", "planar2", "--structure", payload_prior, "--test-end", "0", "--json")
    plain, marked = cli("identify", good_csv, *options), cli("identify", bom, *options)
    assert marked.exit_code == plain.exit_code == 0, marked.stderr
    same = ("samples", "objective", "generators", "disturbance", "mean_width")
    ours, theirs = json.loads(marked.stdout), json.loads(plain.stdout)
    assert {k: ours[k] for k in same} == {k: theirs[k] for k in same}


def test_a_ragged_row_is_named_with_its_columns_and_the_headers(cli, good_csv):
    lines = good_csv.read_text().splitlines()
    lines[40] = "0.16,0.1,0.2"  # line 41 of the file: data row 40
    good_csv.write_text("\n".join(lines) + "\n")
    line = _refused(cli, "identify", good_csv, "--robot", "planar2")
    assert "good.csv:41" in line and "row 40 has 3 columns, the header has 5" in line, line
    assert "inhomogeneous" not in line


def test_a_word_in_a_number_column_is_named_by_line_and_column(cli, good_csv):
    lines = good_csv.read_text().splitlines()
    cells = lines[12].split(",")
    cells[3] = "oops"
    lines[12] = ",".join(cells)
    good_csv.write_text("\n".join(lines) + "\n")
    line = _refused(cli, "identify", good_csv, "--robot", "planar2")
    assert "good.csv:13" in line and "tau1" in line and "'oops' is not a number" in line, line


def test_a_fifo_structure_is_not_called_missing(cli, good_csv, tmp_path):
    fifo = tmp_path / "structure.yaml"
    os.mkfifo(fifo)
    line = _refused(cli, "identify", good_csv, "--robot", "planar2", "--structure", fifo)
    assert "structure.yaml" in line and "not a regular file" in line and "not found" not in line, line


# -- bags ----------------------------------------------------------------------------


def _bag(tmp_path: Path, metadata: str) -> Path:
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_text(metadata)
    return bag


@pytest.mark.parametrize(
    "metadata, expected",
    [
        (
            "a: &a [x, x, x, x, x, x, x, x, x, x]\n"
            + "".join(
                f"{chr(98 + i)}: &{chr(98 + i)} [*{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, "
                f"*{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}]\n"
                for i in range(8)
            ),
            "aliases expanded",
        ),
        ("x: " + "[" * 200 + "]" * 200 + "\n", "nested deeper"),
        ("rosbag2_bagfile_information: {relative_file_paths: [../../etc/passwd]}\n", "outside the bag"),
        ("just: text\n", "not a ROS 2 bag"),
    ],
)
def test_a_hostile_bag_metadata_is_refused_by_the_bounded_loader(cli, tmp_path, metadata, expected):
    bag = _bag(tmp_path, metadata)
    line = _refused(cli, "identify", bag, "--robot", "planar2")
    assert "metadata.yaml" in line and expected in line, line


def test_a_bag_whose_storage_file_is_a_fifo_is_refused(cli, tmp_path):
    bag = _bag(tmp_path, "rosbag2_bagfile_information: {relative_file_paths: [data.db3]}\n")
    os.mkfifo(bag / "data.db3")
    line = _refused(cli, "identify", bag, "--robot", "planar2")
    assert "data.db3" in line and "not a regular file" in line, line


# -- uncertainty.from ----------------------------------------------------------------


@pytest.mark.parametrize(
    "content, expected", [(None, "file not found"), ("[1, 2]\n", "not a robctl uncertainty"), ("a: [\n", "set.yaml:")]
)
def test_uncertainty_from_errors_name_the_key_and_the_specs_line(cli, write_spec, tmp_path, content, expected):
    if content is not None:
        (tmp_path / "set.yaml").write_text(content)
    spec = write_spec(small_spec(uncertainty={"from": "set.yaml"}))
    line = _refused(cli, "validate", spec)
    assert "spec.yaml:" in line and "uncertainty.from" in line and "set.yaml" in line and expected in line, line
    at = next(i for i, text in enumerate(spec.read_text().splitlines(), 1) if "from: set.yaml" in text)
    assert f"spec.yaml:{at}: uncertainty.from: " in line, line


# -- URDF structure ------------------------------------------------------------------

_LINK = (
    '<link name="{}"><inertial><mass value="1"/><origin xyz="0 0 0"/>'
    '<inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>'
)
_JOINT = '<joint name="{}" type="revolute"><parent link="{}"/><child link="{}"/><axis xyz="{}"/>{}</joint>'
_LIMIT = '<limit effort="10" velocity="1" lower="-1" upper="1"/>'


def _urdf(tmp_path: Path, joints: list[tuple[str, str, str, str, str]], links=("a", "b")) -> Path:
    body = "".join(_LINK.format(link) for link in links) + "".join(_JOINT.format(*j) for j in joints)
    path = tmp_path / "arm.urdf"
    path.write_text(f'<robot name="arm"><link name="base"/>{body}</robot>')
    return path


def _urdf_spec(write_spec, urdf: Path) -> Path:
    spec = small_spec(
        robot={"urdf": str(urdf)},
        uncertainty={"scale": 0.1},
        trajectory={"kind": "sinusoid", "amplitude": 0.1, "omega": 1.0, "duration": 0.2},
        controller={"kind": "pd", "kp": 10, "kd": 1},
    )
    return write_spec(spec, "experiment.yaml")


@pytest.mark.parametrize(
    "joints, expected",
    [
        ([("j1", "base", "a", "0 0 0", _LIMIT)], "joint 'j1' has axis xyz='0 0 0'"),
        ([("j1", "base", "a", "0 0 nan", _LIMIT)], "joint 'j1' has axis"),
        (
            [("j1", "base", "a", "0 0 1", _LIMIT), ("j2", "a", "a", "0 0 1", _LIMIT)],
            "joint 'j2' has link 'a' as both its parent and its child",
        ),
        ([("j1", "b", "a", "0 0 1", _LIMIT), ("j2", "a", "b", "0 0 1", _LIMIT)], "form a loop"),
    ],
)
def test_a_zero_axis_or_a_self_parented_joint_is_refused_at_validate(cli, write_spec, tmp_path, joints, expected):
    line = _refused(cli, "validate", _urdf_spec(write_spec, _urdf(tmp_path, joints)))
    assert "arm.urdf" in line and expected in line, line


@pytest.mark.slow
def test_urdfdoms_multi_line_errors_do_not_reach_stderr(write_spec, tmp_path):
    """A revolute joint without <limit>: urdfdom prints two lines per error from C++; the user gets one."""
    urdf = _urdf(tmp_path, [("j1", "base", "a", "0 0 1", "")], links=("a",))
    result = _robctl("validate", _urdf_spec(write_spec, urdf))
    assert result.returncode == 2, result.stderr
    line = _one_line(result.stderr)
    assert "arm.urdf" in line and "does not specify limits" in line, line
    assert "urdf_parser" not in result.stderr and "joint.cpp" not in result.stderr


# -- signals and descriptor limits ---------------------------------------------------


@pytest.mark.slow
def test_identify_under_sigterm_exits_like_run(tmp_path):
    """SIGTERM while identify reads its data: exit 1 and "interrupted", not the shell's 143."""
    path = tmp_path / "big.csv"
    synthetic_csv(path, 1.0, rows=2000)
    head, *rows = path.read_text().splitlines()
    with path.open("w") as stream:  # 1.6 million rows: seconds of parsing
        stream.write(head + "\n")
        for _ in range(800):
            stream.write("\n".join(rows) + "\n")
    proc = subprocess.Popen(
        [sys.executable, "-m", "robctl", "identify", str(path), "--robot", "planar2"],
        cwd=ROOT,
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + TIMEOUT_S
        while time.monotonic() < deadline and proc.poll() is None:  # the CSV open: inside identify
            try:
                if any(os.readlink(fd) == str(path) for fd in Path(f"/proc/{proc.pid}/fd").iterdir()):
                    break
            except OSError:
                pass
            time.sleep(0.01)
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(signal.SIGTERM)
        _, stderr = proc.communicate(timeout=TIMEOUT_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
    assert proc.returncode == 1, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr, stderr


@pytest.mark.slow
def test_a_low_open_file_limit_with_two_workers_is_one_line(write_spec, tmp_path):
    spec = write_spec(
        small_spec(trajectory={"kind": "sinusoid", "amplitude": [0.5, 0.4], "omega": [2.0, 3.0], "duration": 0.2})
    )
    result = _robctl("run", spec, "--samples", "4", "--workers", "2", "--out", tmp_path / "out", limit_files=20)
    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr, result.stderr
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "ulimit -n 20" in errors[0] and "--workers 1" in errors[0], result.stderr
