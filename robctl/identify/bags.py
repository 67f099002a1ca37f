"""ROS 2 bags as identification data: ``sensor_msgs/msg/JointState`` read with `rosbags` (no ROS install).

A bag is a directory with ``metadata.yaml`` and its storage files, sqlite3
(``.db3``) or MCAP (``.mcap``). Of the JointState messages on one topic
(default ``/joint_states``) robctl takes ``position`` (rad) and ``effort``
(N·m) of the robot's joints, mapped by name (the message's order does not
matter, other joints are ignored, a missing joint is an error), at the
message's header stamp. ``velocity`` is not used: q̇ and q̈ come from the
same zero-phase filtering and differentiation as for run files
(`robctl.identify.data`). The effort is taken as measured at the stamp
(synchronous, as a CSV row). Sampling must be uniform in the header stamps
(zero-phase filtering needs it): irregular sampling is rejected, not
resampled, so that every sample fitted is a measured one.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from ..errors import SpecError
from ..robots import Robot

JOINT_STATE = "sensor_msgs/msg/JointState"
DEFAULT_TOPIC = "/joint_states"


def is_bag(path: Path) -> bool:
    """True for a ROS 2 bag directory (one with ``metadata.yaml``)."""
    return path.is_dir() and (path / "metadata.yaml").is_file()


def bag_sha256(path: Path) -> str:
    """SHA-256 over the bag's files (names and bytes, in name order)."""
    digest = hashlib.sha256()
    for item in sorted(p for p in path.iterdir() if p.is_file()):
        digest.update(item.name.encode())
        digest.update(item.read_bytes())
    return digest.hexdigest()


def read_bag(path: Path, robot: Robot, topic: str = DEFAULT_TOPIC) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t s, q rad, τ N·m) of the robot's joints from the JointState messages on ``topic``.

    Raises
    ------
    SpecError
        Not a readable bag, no JointState on ``topic``, a robot joint
        missing from a message, no effort, or stamps not increasing.
    """
    from rosbags.rosbag2 import Reader, ReaderError  # only when a bag is read (≈ 0.1 s)
    from rosbags.serde import SerdeError
    from rosbags.typesys import Stores, get_typestore

    typestore = get_typestore(Stores.ROS2_HUMBLE)
    try:
        with Reader(path) as reader:
            connections = [c for c in reader.connections if c.topic == topic and c.msgtype == JOINT_STATE]
            if not connections:
                found = ", ".join(sorted(f"{c.topic} ({c.msgtype})" for c in reader.connections)) or "none"
                raise SpecError(f"{path}: no {JOINT_STATE} on topic {topic} (topics: {found})", path="--topic")
            rows = [_joint_row(path, typestore.deserialize_cdr(raw, c.msgtype), robot, k)
                    for k, (c, _, raw) in enumerate(reader.messages(connections=connections))]
    except SpecError:
        raise
    except (ReaderError, SerdeError, OSError, KeyError, ValueError) as err:  # a damaged or unsupported bag
        raise SpecError(f"{path}: cannot read the ROS 2 bag ({type(err).__name__}: {err})") from None
    if not rows:
        raise SpecError(f"{path}: no messages on topic {topic}")
    stamps = np.array([row[0] for row in rows], dtype=np.int64)  # ns: exact, also for epoch stamps
    t = (stamps - stamps[0]) * 1e-9
    if np.any(np.diff(stamps) <= 0):
        k = int(np.flatnonzero(np.diff(t) <= 0)[0]) + 1
        raise SpecError(f"{path}: header stamps must increase (message {k} at {t[k]:.9f} s after the first)")
    return t, np.array([row[1] for row in rows]), np.array([row[2] for row in rows])


def _joint_row(path: Path, msg: object, robot: Robot, k: int) -> tuple[int, np.ndarray, np.ndarray]:
    """(header stamp ns, q, τ) of message ``k`` in the robot's joint order."""
    names = list(msg.name)
    missing = [name for name in robot.joint_names if name not in names]
    if missing:
        raise SpecError(f"{path}: message {k} has no joint {', '.join(missing)} of robot {robot.name} "
                        f"(joints in the bag: {', '.join(names) or 'none'})")
    index = [names.index(name) for name in robot.joint_names]
    if len(msg.effort) != len(names) or len(msg.position) != len(names):
        raise SpecError(f"{path}: message {k} lacks position or effort for its joints "
                        "(identification needs measured torque)")
    stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
    return stamp, np.asarray(msg.position)[index], np.asarray(msg.effort)[index]
