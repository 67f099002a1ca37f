"""Identification from logs as real robots record them: jittered stamps, gaps, named columns,
non-finite values, mixed topics, motor current.

The 7-DoF logs are made from one robctl run of a 7-joint arm sampled at 10 kHz: a "1 kHz" log with jitter
picks the samples at stamps whose steps are drawn from 0.7–1.6 ms, with three gaps of 5–10 ms; the uniform
reference takes every 10th sample (1 kHz) with the same gaps cut out.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from scipy import signal

import robctl.identification as ident
from robctl.errors import SpecError
from robctl.robots import load_robot
from robctl.runner import run_loaded
from robctl.spec import spec_from_data
from tests.helpers import ROOT, refused

TYPES = get_typestore(Stores.ROS2_HUMBLE)
JointState = TYPES.types["sensor_msgs/msg/JointState"]
Header, Time = TYPES.types["std_msgs/msg/Header"], TYPES.types["builtin_interfaces/msg/Time"]
EPOCH_NS = 1_734_000_000_000_000_000
FIT = ("--json", "--test-end", "0", "--cutoff", "25")  # 25 Hz: 0.16 s trimmed per segment end


def arm7_urdf(path: Path) -> Path:
    """A 7-joint arm (axes alternating z, y), links of 3.0 … 1.2 kg, a `tool` frame at the end."""
    parts, parent = ['<link name="base_link"/>'], "base_link"
    for i in range(7):
        axis, m = ("0 0 1" if i % 2 == 0 else "0 1 0"), 3.0 - 0.3 * i
        parts.append(
            f'<joint name="j{i + 1}" type="revolute"><parent link="{parent}"/><child link="l{i + 1}"/>'
            f'<origin xyz="{0.0 if i == 0 else 0.25} 0 {0.1 if i == 0 else 0.0}"/><axis xyz="{axis}"/>'
            '<limit lower="-3" upper="3" effort="200" velocity="5"/></joint>'
            f'<link name="l{i + 1}"><inertial><origin xyz="0.12 0 0"/><mass value="{m}"/>'
            f'<inertia ixx="{0.01 * m}" ixy="0" ixz="0" iyy="{0.02 * m}" iyz="0" izz="{0.02 * m}"/>'
            "</inertial></link>"
        )
        parent = f"l{i + 1}"
    parts.append(
        f'<joint name="tool_mount" type="fixed"><parent link="{parent}"/><child link="tool"/>'
        '<origin xyz="0.2 0 0"/></joint><link name="tool"/>'
    )
    path.write_text('<?xml version="1.0"?>\n<robot name="arm7">\n' + "\n".join(parts) + "\n</robot>\n")
    return path


@pytest.fixture(scope="module")
def arm7(tmp_path_factory) -> dict:
    """A 2 s run of the 7-joint arm at 10 kHz (payload 1.5 kg, a 0.3 N·m sinusoidal disturbance, torque noise),
    and the jittered and uniform index sets into its samples."""
    folder = tmp_path_factory.mktemp("arm7")
    urdf = arm7_urdf(folder / "arm7.urdf")
    spec = {
        "name": "arm7",
        "seed": 1,
        "robot": str(urdf),
        "uncertainty": {"payload": {"link": "tool", "mass": [0.0, 3.0]}},
        "nominal": "center",
        "plant": {"payload": 1.5},
        "disturbance": {"kind": "sinusoid", "amplitude": 0.3, "omega": 3.0},
        "trajectory": {
            "kind": "sinusoid",
            "amplitude": [0.4] * 7,
            "omega": [1.0, 1.3, 1.6, 1.9, 2.2, 2.5, 2.8],
            "duration": 2.0,
        },
        "sensors": {"dt": 1e-4, "torque_noise": 0.02},
        "controller": {"kind": "computed_torque", "kp": 400, "kd": 40},
    }
    (result,) = run_loaded(spec_from_data(spec, None, "<input>", None), out_dir=folder)
    assert result.status == "ok"
    robot = load_robot(str(urdf))
    raw = ident.load_data(result.path, robot)
    rng = np.random.default_rng(7)
    steps = rng.integers(7, 17, size=4000)  # 0.7 … 1.6 ms on the 0.1 ms grid
    gaps = [400, 800, 1200]
    steps[gaps] = rng.integers(50, 101, size=3)  # 5 … 10 ms
    jitter = np.cumsum(np.r_[0, steps])
    jitter = jitter[jitter < raw.t.size]
    spans = [(raw.t[jitter[g]], raw.t[jitter[g + 1]]) for g in gaps]
    uniform = np.arange(0, raw.t.size, 10)
    for a, b in spans:
        uniform = uniform[~((raw.t[uniform] > a) & (raw.t[uniform] < b))]
    prior = folder / "prior.yaml"
    prior.write_text(yaml.safe_dump({"payload": {"link": "tool", "mass": [0.0, 5.0]}}))
    return {
        "folder": folder,
        "urdf": urdf,
        "robot": robot,
        "run": result.path,
        "raw": raw,
        "jitter": jitter,
        "uniform": uniform,
        "spans": spans,
        "prior": prior,
    }


def write_csv(
    path: Path, raw, rows: np.ndarray, joints: list[str], order: list[int] | None = None, extra: bool = False
) -> Path:
    """Columns t, q_<joint>…, tau_<joint>… (joints in ``order``), full precision; optionally an extra column."""
    order = list(range(len(joints))) if order is None else order
    names = ["t", *(f"q_{joints[j]}" for j in order), *(f"tau_{joints[j]}" for j in order)]
    table = [raw.t[rows], raw.q[rows][:, order], raw.tau[rows][:, order]]
    if extra:
        names.insert(1, "temperature_C")
        table.insert(1, np.full(rows.size, 31.5))
    with path.open("w") as f:
        f.write(",".join(names) + "\n")
        np.savetxt(f, np.column_stack(table), delimiter=",", fmt="%.17g")
    return path


def write_bag(
    path: Path,
    raw,
    rows: np.ndarray,
    joints: list[str],
    storage: StoragePlugin,
    order: list[int],
    gripper: bool = True,
    stamps_ns: np.ndarray | None = None,
) -> Path:
    """JointState messages at the rows' stamps (joints in ``order``), and a second publisher's gripper-only
    messages between them on the same topic."""
    stamps = EPOCH_NS + np.round(raw.t[rows] * 1e9).astype(np.int64) if stamps_ns is None else stamps_ns
    with Writer(path, version=9, storage_plugin=storage) as writer:
        connection = writer.add_connection("/joint_states", JointState.__msgtype__, typestore=TYPES)

        def put(ns: int, names: list[str], q: np.ndarray, tau: np.ndarray, received: int) -> None:
            msg = JointState(
                header=Header(stamp=Time(sec=int(ns) // 10**9, nanosec=int(ns) % 10**9), frame_id=""),
                name=names,
                position=q,
                velocity=np.zeros(len(names)),
                effort=tau,
            )
            writer.write(connection, received, TYPES.serialize_cdr(msg, JointState.__msgtype__))

        for k, row in enumerate(rows):
            received = EPOCH_NS + int(round(raw.t[row] * 1e9)) + 200_000  # 0.2 ms transport delay
            put(stamps[k], [joints[j] for j in order], raw.q[row, order], raw.tau[row, order], received)
            if gripper and k % 5 == 0:
                put(stamps[k] + 300_000, ["gripper_finger"], np.array([0.01]), np.array([2.0]), received + 300_000)
    return path


def fit(cli, *args) -> dict:
    result = cli("identify", *args)
    assert result.exit_code == 0, result.stderr
    return json.loads(result.stdout)


@pytest.fixture(scope="module")
def uniform_report(arm7, tmp_path_factory) -> dict:
    """The set fitted to the same run's uniform 1 kHz samples (the same gaps cut out)."""
    from typer.testing import CliRunner

    from robctl.cli import app

    path = write_csv(
        tmp_path_factory.mktemp("uniform") / "uniform.csv", arm7["raw"], arm7["uniform"], arm7["robot"].joint_names
    )
    result = CliRunner().invoke(
        app,
        [str(a) for a in ("identify", path, "--robot", arm7["urdf"], "--structure", arm7["prior"], *FIT)],
        catch_exceptions=False,
    )
    assert result.exit_code == 0, result.stderr
    report = json.loads(result.stdout)
    assert len(report["data"][0]["segments"]) == 4 and report["data"][0]["stamps"]["resampled_segments"] == 0
    return report


def check_like_uniform(report: dict, uniform: dict, spans: list[tuple[float, float]], t0: float = 0.0) -> None:
    """Contained, four segments split at the three gaps, resampled, objective within 1 % of the uniform fit's."""
    assert report["training"]["contained_fraction"] == 1.0
    [data] = report["data"]
    segments = data["segments"]
    assert len(segments) == 4 and all(seg["resampled"] and seg["samples"] > 100 for seg in segments)
    for (a, b), before, after in zip(spans, segments[:-1], segments[1:]):
        assert before["end_s"] <= a - t0 + 1e-9 and after["start_s"] >= b - t0 - 1e-9  # never bridged
    stamps = data["stamps"]
    assert 0.0007 <= stamps["median_step_s"] <= 0.0016 and stamps["p99_step_s"] <= 0.0016 + 1e-9
    assert 0.005 <= stamps["max_step_s"] <= 0.0101
    assert report["objective"] == pytest.approx(uniform["objective"], rel=0.01)


@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_a_jittered_log_with_gaps_identifies_like_its_uniform_samples(arm7, uniform_report, cli, tmp_path):
    path = write_csv(tmp_path / "jitter.csv", arm7["raw"], arm7["jitter"], arm7["robot"].joint_names)
    report = fit(cli, path, "--robot", arm7["urdf"], "--structure", arm7["prior"], "--rate", "1000", *FIT)
    check_like_uniform(report, uniform_report, arm7["spans"])
    assert report["data"][0]["stamps"]["nominal_rate_hz"] == pytest.approx(1000.0)


@pytest.mark.parametrize("storage", [StoragePlugin.SQLITE3, StoragePlugin.MCAP])
def test_a_jittered_bag_with_another_joint_order_and_a_gripper_publisher(storage, arm7, uniform_report, cli, tmp_path):
    joints = arm7["robot"].joint_names
    bag = write_bag(tmp_path / "bag", arm7["raw"], arm7["jitter"], joints, storage, order=[6, 2, 0, 5, 1, 4, 3])
    report = fit(cli, bag, "--robot", arm7["urdf"], "--structure", arm7["prior"], "--rate", "1000", *FIT)
    check_like_uniform(report, uniform_report, arm7["spans"], t0=arm7["raw"].t[0])  # bag: s after its first
    skipped = report["data"][0]["skipped_messages"]
    assert skipped == (arm7["jitter"].size + 4) // 5  # every gripper-only message, counted
    assert any("without all joints" in note for note in report["notes"])


def test_shuffled_csv_columns_give_the_same_set_and_extra_columns_a_note(arm7, cli, tmp_path):
    """Columns are matched by their header names, not by position: a shuffled header gives the same set;
    extra columns get a note."""
    joints, rows = arm7["robot"].joint_names, np.arange(0, 9000, 10)  # 0.9 s at 1 kHz, no gap
    ordered = write_csv(tmp_path / "ordered.csv", arm7["raw"], rows, joints)
    shuffled = write_csv(tmp_path / "shuffled.csv", arm7["raw"], rows, joints, order=[3, 6, 0, 2, 5, 1, 4])
    common = ("--robot", arm7["urdf"], "--structure", arm7["prior"], *FIT)
    a, b = fit(cli, ordered, *common), fit(cli, shuffled, *common)
    assert a["objective"] == b["objective"] and a["generators"] == b["generators"]
    assert a["disturbance"] == b["disturbance"]
    extra = fit(
        cli,
        write_csv(tmp_path / "extra.csv", arm7["raw"], rows, joints, order=[6, 5, 4, 3, 2, 1, 0], extra=True),
        *common,
    )
    assert extra["objective"] == a["objective"]
    assert any("temperature_C" in note and "ignored" in note for note in extra["notes"])


def test_a_csv_missing_a_joint_is_refused_naming_it(arm7, cli, tmp_path):
    path = write_csv(
        tmp_path / "six.csv", arm7["raw"], arm7["uniform"][:300], arm7["robot"].joint_names, order=[0, 1, 2, 4, 5, 6]
    )
    message = refused(cli, path, "--robot", arm7["urdf"])
    assert "q_j4" in message and "tau_j4" in message and "joint j4" in message


def test_an_ambiguous_positional_header_is_refused(cli, tmp_path):
    from tests.helpers import synthetic_csv

    path = synthetic_csv(tmp_path / "d.csv", 1.0)
    text = path.read_text().splitlines()
    text[0] = "t,pitch,yaw,tau_a,tau_b"  # names that are no joints, no positional form either
    path.write_text("\n".join(text) + "\n")
    assert "no column q_joint1" in refused(cli, path, "--robot", "planar2")
    text[0] = "t,yaw,pitch,torque2,torque1"
    path.write_text("\n".join(text) + "\n")
    message = refused(cli, path, "--robot", "planar2")
    assert "no torque columns" in message
    text[0] = "t,q2,q1,tau2,tau1"  # numbered, but not in order: ambiguous
    path.write_text("\n".join(text) + "\n")
    message = refused(cli, path, "--robot", "planar2")
    assert "name the columns by joint" in message and "q_joint1" in message


# --- non-finite values: one rule for every reader ------------------------------------------------------


@pytest.fixture(scope="module")
def planar_run(tmp_path_factory) -> Path:
    from tests.helpers import small_spec

    folder = tmp_path_factory.mktemp("planar")
    data = small_spec(
        sensors={"dt": 0.004, "torque_noise": 0.05},
        trajectory={"kind": "sinusoid", "amplitude": [0.5, 0.4], "omega": [2.0, 3.0], "duration": 3.0},
    )
    (result,) = run_loaded(spec_from_data(data, None, "<input>", None), out_dir=folder)
    return result.path


def nan_files(planar_run: Path, folder: Path) -> dict[str, tuple[Path, str]]:
    """A NaN at the middle of a run file, a CSV and a bag; and how each names its place."""
    robot = load_robot("planar2")
    raw = ident.load_data(planar_run, robot)
    run = folder / "nan.h5"
    shutil.copy(planar_run, run)
    with h5py.File(run, "r+") as f:
        f["q_meas"][300, 0] = np.nan
    csv = write_csv(folder / "nan.csv", raw, np.arange(raw.t.size), robot.joint_names)
    lines = csv.read_text().splitlines()
    cells = lines[300].split(",")
    cells[4] = "nan"  # tau_joint2 of data row 299
    lines[300] = ",".join(cells)
    csv.write_text("\n".join(lines) + "\n")
    tau = raw.tau.copy()
    tau[300, 1] = np.nan
    bag = write_bag(
        folder / "nan-bag",
        type(raw)(raw.path, "", raw.t, raw.q, tau),
        np.arange(raw.t.size),
        robot.joint_names,
        StoragePlugin.SQLITE3,
        order=[1, 0],
        gripper=False,
    )
    return {"run": (run, "sample 300"), "csv": (csv, "line 301"), "bag": (bag, "message 300")}


@pytest.mark.parametrize("kind", ["run", "csv", "bag"])
def test_a_nan_is_refused_naming_the_sample_or_dropped_and_counted(kind, planar_run, cli, tmp_path):
    path, where = nan_files(planar_run, tmp_path)[kind]
    message = refused(cli, path, "--robot", "planar2")
    assert path.name in message and where in message and "non-finite" in message
    assert "joint1" in message if kind == "run" else "joint2" in message
    out = tmp_path / "set.yaml"
    report = fit(cli, path, "--robot", "planar2", "--drop-nonfinite", "--out", out, "--test-end", "0", "--json")
    [data] = report["data"]
    assert (
        data["dropped_nonfinite"] == 1
    )  # (a run file's NaN torque would spoil two: it is averaged over two intervals)
    assert len(data["segments"]) == 2  # the dropped sample is a gap: never interpolated across
    assert np.isfinite(report["objective"]) and report["training"]["contained_fraction"] == 1.0
    assert ".nan" not in out.read_text().lower()
    written = yaml.safe_load(out.read_text())
    numbers = np.array([written["disturbance"]["center"], written["disturbance"]["radius"]], dtype=float)
    assert np.isfinite(numbers).all() and np.isfinite(list(written["parameters"]["center"].values())).all()


def test_a_nan_in_a_bag_never_gives_a_set(planar_run, cli, tmp_path):
    """A NaN in a bag is exit 2 and writes no set file (never a YAML full of null)."""
    path, _ = nan_files(planar_run, tmp_path)["bag"]
    out = tmp_path / "set.yaml"
    result = cli("identify", path, "--robot", "planar2", "--out", out)
    assert result.exit_code == 2 and not out.exists()


# --- stamps: uniform is a no-op, duplicates, backwards, window, receive time ----------------------------


def test_uniform_stamps_are_used_as_read_bit_for_bit(planar_run, tmp_path):
    """No interpolation when stamps are uniform to rounding: the samples are the file's, bitwise."""
    robot = load_robot("planar2")
    ingested = ident.load_segments(planar_run, robot)
    [segment] = ingested.segments
    assert segment.step is None and ingested.info["stamps"]["resampled_segments"] == 0
    run = h5py.File(planar_run)
    t, q, tau = run["time"][()], run["q_meas"][()], run["tau_meas"][()]
    np.testing.assert_array_equal(segment.t, t[1:-1])
    np.testing.assert_array_equal(segment.q, q[1:-1])
    np.testing.assert_array_equal(segment.tau, 0.5 * (tau[1:-1] + tau[2:]))
    # uniform stamps: one Butterworth sosfiltfilt over the whole file, np.gradient, trim
    filt = ident.DerivativeFilter()
    dt = t[2] - t[1]
    sos = signal.butter(filt.order, filt.cutoff_hz, fs=1.0 / dt, output="sos")
    q_ref = signal.sosfiltfilt(sos, q[1:-1], axis=0)
    ddq_ref = np.gradient(np.gradient(q_ref, dt, axis=0), dt, axis=0)
    trim = int(np.ceil(4.0 / filt.cutoff_hz / dt - 1e-9))
    samples = ident.prepare_samples([planar_run], robot, filt)
    np.testing.assert_array_equal(samples.q, q_ref[trim:-trim])
    np.testing.assert_array_equal(samples.ddq, ddq_ref[trim:-trim])
    # stamps printed with 6 decimals (rounded, not exactly uniform in binary) are not interpolated either
    raw = ident.load_data(planar_run, robot)
    csv = tmp_path / "rounded.csv"
    with csv.open("w") as f:
        f.write("t,q_joint1,q_joint2,tau_joint1,tau_joint2\n")
        np.savetxt(f, np.column_stack([raw.t, raw.q, raw.tau]), delimiter=",", fmt=["%.6f"] + ["%.17g"] * 4)
    [rounded] = ident.load_segments(csv, robot).segments
    assert rounded.step is None
    np.testing.assert_array_equal(rounded.q, raw.q)
    np.testing.assert_array_equal(rounded.t, np.round(raw.t, 6))


def test_duplicated_stamps_keep_the_first_and_backwards_time_is_refused(planar_run, cli, tmp_path):
    robot = load_robot("planar2")
    raw = ident.load_data(planar_run, robot)
    rows = np.r_[np.arange(400), 399, 399, np.arange(400, raw.t.size)]  # sample 399 three times
    path = write_csv(tmp_path / "dup.csv", raw, rows, robot.joint_names)
    report = fit(cli, path, "--robot", "planar2", "--json", "--test-end", "0")
    assert report["data"][0]["duplicates"] == 2 and len(report["data"][0]["segments"]) == 1
    plain = fit(
        cli,
        write_csv(tmp_path / "plain.csv", raw, np.arange(raw.t.size), robot.joint_names),
        "--robot",
        "planar2",
        "--json",
        "--test-end",
        "0",
    )
    assert report["objective"] == plain["objective"]
    back = np.r_[np.arange(400), 390, np.arange(400, raw.t.size)]
    path = write_csv(tmp_path / "back.csv", raw, back, robot.joint_names)
    message = refused(cli, path, "--robot", "planar2")
    assert "time goes backwards at line 402" in message


def test_window_crops_each_file(planar_run, cli, tmp_path):
    report = fit(cli, planar_run, "--window", "0.5:2.5", "--json", "--test-end", "0")
    [segment] = report["data"][0]["segments"]
    assert 0.5 <= segment["start_s"] < 0.51 and 2.49 < segment["end_s"] <= 2.5
    assert report["data"][0]["window_s"] == [0.5, 2.5]
    assert "START:END" in refused(cli, planar_run, "--window", "2.5")
    assert "not before its end" in refused(cli, planar_run, "--window", "2:1")


def test_zero_header_stamps_fall_back_to_the_receive_time(planar_run, cli, tmp_path):
    robot = load_robot("planar2")
    raw = ident.load_data(planar_run, robot)
    rows = np.arange(raw.t.size)
    stamps = EPOCH_NS + np.round(raw.t * 1e9).astype(np.int64)
    stamps[50:60] = 0  # a driver that did not fill the header
    bag = write_bag(
        tmp_path / "zero",
        raw,
        rows,
        robot.joint_names,
        StoragePlugin.MCAP,
        order=[0, 1],
        gripper=False,
        stamps_ns=stamps,
    )
    result = cli("identify", bag, "--robot", "planar2", "--json", "--test-end", "0")
    assert result.exit_code == 0, result.stderr
    assert "receive time" in result.stderr and "message 50" in result.stderr
    report = json.loads(result.stdout)
    assert report["data"][0]["stamps"]["resampled_segments"] == 0  # receive times are uniform here


# --- motor current instead of torque ----------------------------------------------------------------------


@pytest.fixture(scope="module")
def rled_run(tmp_path_factory) -> Path:
    """3 s of rled1 (brushed DC motor, gain 0.9 N·m/A) under PD with a current loop; /current_meas in A."""
    folder = tmp_path_factory.mktemp("rled")
    spec = {
        "name": "rled",
        "seed": 2,
        "robot": "rled1",
        "nominal": "center",
        "plant": "center",
        "trajectory": {"kind": "sinusoid", "offset": 1.0, "amplitude": 1.0, "omega": 2.0, "duration": 3.0},
        "sensors": {"dt": 0.002},
        "controller": {"kind": "pd", "kp": 40, "kd": 4, "current_loop": {"kp": 20.0, "ki": 100.0}},
    }
    (result,) = run_loaded(spec_from_data(spec, None, "<input>", None), out_dir=folder)
    assert result.status == "ok"
    return result.path


def test_a_current_log_with_its_gains_gives_the_torque_logs_set(rled_run, cli, tmp_path):
    """The run file logs torque N K_T I; the same run's armature current (A) with the sidecar's gain."""
    robot = load_robot("rled1")
    gain = robot.sidecar.joints["joint1"].torque_per_amp  # 0.9 N·m/A: K_T × gear ratio 1
    with h5py.File(rled_run) as f:
        t, q, amps = f["time"][1:-1], f["q_meas"][1:-1], f["current_meas"][1:-1]
    current = tmp_path / "current.csv"
    with current.open("w") as f:
        f.write("t,q_joint1,i_joint1\n")
        np.savetxt(f, np.column_stack([t, q, amps]), delimiter=",", fmt="%.17g")
    common = ("--robot", "rled1", "--json", "--test-end", "0")
    by_torque = fit(cli, rled_run, *common)
    by_current = fit(cli, current, "--effort", "current", *common)  # the gain from robots/rled1.yaml
    assert by_current["samples"] == by_torque["samples"]
    assert by_current["objective"] == pytest.approx(by_torque["objective"], rel=1e-9)
    for a, b in zip(
        by_current["generators"] + by_current["disturbance"], by_torque["generators"] + by_torque["disturbance"]
    ):
        assert (a["lower"], a["upper"]) == pytest.approx((b["lower"], b["upper"]), rel=1e-9, abs=1e-12)
    reversed_ = tmp_path / "reversed.csv"  # a motor wired the other way: a negative gain on the command line
    with reversed_.open("w") as f:
        f.write("t,q_joint1,current_joint1\n")
        np.savetxt(f, np.column_stack([t, q, -amps]), delimiter=",", fmt="%.17g")
    by_negative = fit(cli, reversed_, "--effort", "current", "--torque-per-amp", f"joint1={-gain}", *common)
    assert by_negative["objective"] == pytest.approx(by_torque["objective"], rel=1e-9)
    assert "--effort current" in refused(cli, current, "--robot", "rled1")  # amperes are not N·m
    message = refused(cli, current, "--robot", "planar2", "--effort", "current")
    assert "torque per amp of joint joint1" in message
    assert "JOINT=GAIN" in refused(cli, current, "--robot", "rled1", "--effort", "current", "--torque-per-amp", "0.9")
    assert "run file records joint torque" in refused(cli, rled_run, "--effort", "current")


def test_a_run_file_of_another_robot_is_refused_by_joint_name(planar_run, cli, tmp_path):
    urdf = tmp_path / "renamed.urdf"
    text = (ROOT / "robots" / "planar2.urdf").read_text()
    urdf.write_text(text.replace('"joint2"', '"elbow"'))
    message = refused(cli, planar_run, "--robot", urdf)
    assert "elbow" in message and "joint1, joint2" in message


def test_the_python_api_takes_the_ingest_options(planar_run, tmp_path):
    import robctl

    robot = load_robot("planar2")
    raw = ident.load_data(planar_run, robot)
    rows = np.r_[np.arange(300), np.arange(305, raw.t.size)]  # a 24 ms hole in 4 ms samples
    path = write_csv(tmp_path / "hole.csv", raw, rows, robot.joint_names)
    split = robctl.identify(path, robot="planar2", test_end=0)
    assert [len(f["segments"]) for f in split.report["data"]] == [2]  # default gap: 3 steps, 12 ms
    bridged = robctl.identify(path, robot="planar2", test_end=0, max_gap_s=0.05, window=(0.2, 2.9))
    [data] = bridged.report["data"]
    assert len(data["segments"]) == 1 and data["segments"][0]["resampled"] and data["window_s"] == [0.2, 2.9]
    assert data["stamps"]["max_step_s"] == pytest.approx(0.024)
    with pytest.raises(SpecError, match="greater than 0"):
        robctl.identify(path, robot="planar2", rate_hz=-1.0)


def test_a_set_with_non_finite_values_is_never_written():
    from types import SimpleNamespace

    from robctl.identification.api import refuse_nonfinite_set

    finite = SimpleNamespace(
        parameters=SimpleNamespace(center=np.zeros(3), generators=np.eye(3)),
        disturbance=SimpleNamespace(center=np.zeros(2), radius=np.ones(2)),
    )
    refuse_nonfinite_set(SimpleNamespace(uset=finite, solution=SimpleNamespace(status="Optimal")))
    finite.disturbance.radius[1] = np.nan
    with pytest.raises(SpecError, match="disturbance radius.*not written"):
        refuse_nonfinite_set(SimpleNamespace(uset=finite, solution=SimpleNamespace(status="Optimal")))
