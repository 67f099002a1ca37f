"""ROS 2 bags: identify from sensor_msgs/msg/JointState in sqlite3 and MCAP bags."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from robctl.identification import load_data
from robctl.robots import load_robot
from tests.helpers import PRIOR, refused

TYPES = get_typestore(Stores.ROS2_HUMBLE)
JointState = TYPES.types["sensor_msgs/msg/JointState"]
Header, Time = TYPES.types["std_msgs/msg/Header"], TYPES.types["builtin_interfaces/msg/Time"]
EPOCH_NS = 1_734_000_000_000_000_000  # a wall-clock stamp: must not cost precision


def write_bag(
    path: Path,
    t: np.ndarray,
    q: np.ndarray,
    tau: np.ndarray,
    names: list[str],
    storage: StoragePlugin,
    topic: str = "/joint_states",
    order: list[int] | None = None,
) -> Path:
    """A bag of JointState messages (joints in ``order``, plus an extra joint) stamped EPOCH_NS + t."""
    order = order if order is not None else list(range(len(names)))
    with Writer(path, version=9, storage_plugin=storage) as writer:
        connection = writer.add_connection(topic, JointState.__msgtype__, typestore=TYPES)
        for k in range(t.size):
            ns = EPOCH_NS + int(round(t[k] * 1e9))
            msg = JointState(
                header=Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id=""),
                name=[names[i] for i in order] + ["gripper"],
                position=np.r_[q[k, order], 0.0],
                velocity=np.zeros(len(order) + 1),
                effort=np.r_[tau[k, order], 0.0],
            )
            writer.write(connection, ns, TYPES.serialize_cdr(msg, JointState.__msgtype__))
    return path


def bag_of_run(run_path: Path, folder: Path, storage: StoragePlugin, **kwargs) -> Path:
    """The run file's measured data (its torque aligned to the stamps, `load_data`) as a bag."""
    robot = load_robot("planar2")
    raw = load_data(run_path, robot)
    return write_bag(
        folder / f"bag-{storage.name.lower()}", raw.t, raw.q, raw.tau, robot.joint_names, storage, **kwargs
    )


@pytest.mark.parametrize("storage", [StoragePlugin.SQLITE3, StoragePlugin.MCAP])
def test_a_bag_gives_the_set_of_its_run_file(storage, run_file, cli, tmp_path):
    bag = bag_of_run(run_file, tmp_path, storage, order=[1, 0])  # joints in another order than the URDF's
    prior = tmp_path / "prior.yaml"
    prior.write_text(yaml.safe_dump(PRIOR))
    common = ("--structure", prior, "--json", "--test-end", "0")
    from_run = json.loads(cli("identify", run_file, *common).stdout)
    result = cli("identify", bag, "--robot", "planar2", *common)
    assert result.exit_code == 0, result.stderr
    from_bag = json.loads(result.stdout)
    assert from_bag["samples"] == from_run["samples"]
    assert from_bag["objective"] == pytest.approx(from_run["objective"], rel=0.01)
    for a, b in zip(from_bag["generators"], from_run["generators"]):
        assert a["lower"] == pytest.approx(b["lower"], rel=1e-3) and a["upper"] == pytest.approx(b["upper"], rel=1e-3)


def test_a_missing_joint_is_refused(run_file, cli, tmp_path):
    robot = load_robot("planar2")
    raw = load_data(run_file, robot)
    bag = write_bag(tmp_path / "bag", raw.t, raw.q, raw.tau, ["joint1", "elbow"], StoragePlugin.SQLITE3)
    message = refused(cli, bag, "--robot", "planar2")
    assert "no joint joint2" in message


def test_another_topic_is_refused_and_irregular_stamps_resampled(run_file, cli, tmp_path):
    robot = load_robot("planar2")
    raw = load_data(run_file, robot)
    bag = write_bag(tmp_path / "bag", raw.t, raw.q, raw.tau, robot.joint_names, StoragePlugin.MCAP, topic="/js")
    assert "no sensor_msgs/msg/JointState on topic /joint_states" in refused(cli, bag, "--robot", "planar2")
    t = raw.t.copy()
    t[100:] += 0.001  # one late message: the segment is resampled, not refused
    jittery = write_bag(tmp_path / "jittery", t, raw.q, raw.tau, robot.joint_names, StoragePlugin.SQLITE3)
    result = cli("identify", jittery, "--robot", "planar2", "--json", "--test-end", "0")
    assert result.exit_code == 0, result.stderr
    [data] = json.loads(result.stdout)["data"]
    assert data["stamps"]["resampled_segments"] == 1 and len(data["segments"]) == 1
    assert data["stamps"]["max_step_s"] == pytest.approx(0.005) and data["stamps"]["median_step_s"] == pytest.approx(
        0.004
    )
    assert data["skipped_messages"] == 0  # the extra joint in each message is ignored, not a skip
    assert "not a ROS 2 bag" in refused(cli, tmp_path, "--robot", "planar2")


def test_header_stamps_going_backwards_fall_back_to_the_receive_time(run_file, cli, tmp_path):
    robot = load_robot("planar2")
    raw = load_data(run_file, robot)
    t = raw.t.copy()
    t[200] = t[150]  # a header stamp from the past; the recorder's receive time is fine
    bag = tmp_path / "back"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.SQLITE3) as writer:
        connection = writer.add_connection("/joint_states", JointState.__msgtype__, typestore=TYPES)
        for k in range(t.size):
            ns = EPOCH_NS + int(round(t[k] * 1e9))
            msg = JointState(
                header=Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id=""),
                name=robot.joint_names,
                position=raw.q[k],
                velocity=np.zeros(2),
                effort=raw.tau[k],
            )
            writer.write(
                connection,
                EPOCH_NS + int(round(raw.t[k] * 1e9)) + 1000,
                TYPES.serialize_cdr(msg, JointState.__msgtype__),
            )
    result = cli("identify", bag, "--robot", "planar2", "--json", "--test-end", "0")
    assert result.exit_code == 0, result.stderr
    assert "go backwards at message 200" in result.stderr and "receive time" in result.stderr
    assert json.loads(result.stdout)["data"][0]["stamps"]["resampled_segments"] == 0


def test_the_python_api_reads_a_bag_with_its_topic(run_file, tmp_path):
    import robctl

    bag = bag_of_run(run_file, tmp_path, StoragePlugin.MCAP, topic="/arm/joint_states")
    prior = tmp_path / "prior.yaml"
    prior.write_text(yaml.safe_dump(PRIOR))
    from_run = robctl.identify(run_file, structure=str(prior))
    from_bag = robctl.identify(bag, robot="planar2", structure=str(prior), topic="/arm/joint_states")
    assert from_bag.report["samples"] == from_run.report["samples"]
    assert from_bag.report["objective"] == pytest.approx(from_run.report["objective"], rel=0.01)


def test_held_out_bags_are_read_with_the_same_topic(run_file, tmp_path):
    import robctl

    bag = bag_of_run(run_file, tmp_path, StoragePlugin.SQLITE3, topic="/arm/joint_states")
    prior = tmp_path / "prior.yaml"
    prior.write_text(yaml.safe_dump(PRIOR))
    result = robctl.identify(run_file, structure=str(prior), validate=[bag], topic="/arm/joint_states")
    assert result.report["validation"]["samples"] == result.report["samples"]
    assert result.report["validation"]["contained_fraction"] > 0.95  # the same motion, as a bag
