"""ROS 2 bags as identification data: ``sensor_msgs/msg/JointState`` read with `rosbags` (no ROS install).

A bag is a directory with ``metadata.yaml`` and its storage files, sqlite3
(``.db3``) or MCAP (``.mcap``). Of the JointState messages on one topic
(default ``/joint_states``, every connection on it: several publishers are
merged in time order) robctl takes ``position`` (rad) and ``effort`` (N·m, or
A with ``--effort current``) of the robot's joints, mapped by name (the
message's order does not matter, other joints are ignored). A message that
does not carry all the robot's joints (a gripper publishing on the same
topic) is skipped and counted; if no message carries them all, the missing
joints are named. ``velocity`` is not used: q̇ and q̈ come from the same
zero-phase filtering and differentiation as for run files
(`robctl.identification.data`). The effort is taken as measured at the stamp
(synchronous, as a CSV row).

Stamps: the header stamp of each message, in nanoseconds (exact for
wall-clock epochs). Where header stamps are zero or go backwards (a driver
that does not fill them, or publishers with unsynchronised clocks), the whole
bag falls back to the receive time the recorder logged, with a warning. The
common ingest (`robctl.identification.data.load_segments`) then drops duplicated
stamps, splits at gaps and resamples jittered stamps onto a uniform grid.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import SpecError
from ..paths import check_input
from ..robots import Robot

JOINT_STATE = "sensor_msgs/msg/JointState"
DEFAULT_TOPIC = "/joint_states"


@dataclass(frozen=True)
class BagLog:
    """The robot's JointState samples of one bag, in time order.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Stamp, s after the first message's.
    q : ndarray, shape (N, n)
        Position, rad, in the robot's joint order.
    effort : ndarray, shape (N, n)
        Effort as logged (N·m, or A for a current log).
    message : ndarray of int, shape (N,)
        Index of each sample's message among the topic's messages (receive order).
    skipped : int
        Messages on the topic without all the robot's joints.
    warnings : list of str
        E.g. the fall-back to receive time.
    """

    t: np.ndarray
    q: np.ndarray
    effort: np.ndarray
    message: np.ndarray
    skipped: int = 0
    warnings: list[str] = field(default_factory=list)


def is_bag(path: Path) -> bool:
    """True for a ROS 2 bag directory (one with ``metadata.yaml``, of any file type: `check_bag_files` checks it)."""
    return path.is_dir() and (path / "metadata.yaml").exists()


def bag_sha256(path: Path) -> str:
    """SHA-256 over the bag's files (names and bytes, in name order)."""
    digest = hashlib.sha256()
    for item in sorted(p for p in path.iterdir() if p.is_file()):
        digest.update(item.name.encode())
        with open(item, "rb") as stream:
            for block in iter(lambda: stream.read(1 << 20), b""):
                digest.update(block)
    return digest.hexdigest()


def read_bag(path: Path, robot: Robot, topic: str = DEFAULT_TOPIC) -> BagLog:
    """The robot's joints from the JointState messages on ``topic`` (`BagLog`), merged in time order.

    Raises
    ------
    SpecError
        Not a readable bag, no JointState on ``topic``, no message carrying
        all the robot's joints, or one without position or effort.
    """
    from rosbags.rosbag2 import Reader, ReaderError  # only when a bag is read (≈ 0.1 s)
    from rosbags.serde import SerdeError
    from rosbags.typesys import Stores, get_typestore

    check_bag_files(path)
    typestore = get_typestore(Stores.ROS2_HUMBLE)
    header_ns, receive_ns, index, q, effort, source = [], [], [], [], [], []
    skipped, seen_names = 0, set()
    try:
        with Reader(path) as reader:
            connections = [c for c in reader.connections if c.topic == topic and c.msgtype == JOINT_STATE]
            if not connections:
                found = ", ".join(sorted(f"{c.topic} ({c.msgtype})" for c in reader.connections)) or "none"
                raise SpecError(f"{path}: no {JOINT_STATE} on topic {topic} (topics: {found})", path="--topic")
            for k, (c, received, raw) in enumerate(reader.messages(connections=connections)):
                msg = typestore.deserialize_cdr(raw, c.msgtype)
                names = list(msg.name)
                position = _columns(names, robot.joint_names)
                if position is None:
                    skipped += 1
                    seen_names.update(names)
                    continue
                if len(msg.effort) != len(names) or len(msg.position) != len(names):
                    raise SpecError(
                        f"{path}: message {k} lacks position or effort for its joints "
                        "(identification needs measured torque)"
                    )
                header_ns.append(int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec))
                receive_ns.append(int(received))
                index.append(k)
                source.append(c.id)
                q.append(np.asarray(msg.position, dtype=float)[position])
                effort.append(np.asarray(msg.effort, dtype=float)[position])
    except SpecError:
        raise
    except (ReaderError, SerdeError, OSError, KeyError, ValueError) as err:  # a damaged or unsupported bag
        raise SpecError(f"{path}: cannot read the ROS 2 bag ({type(err).__name__}: {err})") from None
    if not index:
        if not skipped:
            raise SpecError(f"{path}: no messages on topic {topic}")
        missing = [name for name in robot.joint_names if name not in seen_names]
        raise SpecError(
            f"{path}: no message on {topic} carries all joints of robot {robot.name} "
            f"(no joint {', '.join(missing) or 'set complete in one message'}; "
            f"joints in the bag: {', '.join(sorted(seen_names)) or 'none'})"
        )
    stamps, warnings = _stamps(
        np.array(header_ns, dtype=np.int64), np.array(receive_ns, dtype=np.int64), np.array(index), np.array(source)
    )
    order = np.argsort(stamps, kind="stable")  # publishers merged by stamp (receive order on ties)
    stamps = stamps[order]
    t = (stamps - stamps[0]) * 1e-9  # ns differences are exact, also for epoch stamps
    return BagLog(t, np.array(q)[order], np.array(effort)[order], np.array(index)[order], skipped, warnings)


def check_bag_files(path: Path) -> None:
    """Check a bag's files before `rosbags` opens them: ``metadata.yaml`` and its storage files.

    ``metadata.yaml`` is parsed with robctl's bounded YAML loader
    (`robctl.yamlio.load_yaml`: size, depth and alias caps), since `rosbags`
    parses it with an unbounded one; every storage file it lists must be a
    regular file inside the bag (a FIFO would block the open).

    Raises
    ------
    SpecError
        ``metadata.yaml`` not a regular file, too large, too deep, an alias
        bomb or not a mapping; a storage file missing, outside the bag or not
        a regular file.
    """
    from ..yamlio import load_yaml

    metadata = path / "metadata.yaml"
    check_input(metadata, "bag metadata")
    data, _ = load_yaml(metadata)
    info = data.get("rosbag2_bagfile_information") if isinstance(data, dict) else None
    if not isinstance(info, dict):
        raise SpecError("not a ROS 2 bag's metadata (no mapping rosbag2_bagfile_information)", file=str(metadata))
    files = info.get("relative_file_paths") or []
    if not isinstance(files, list):
        raise SpecError("relative_file_paths is not a list", file=str(metadata))
    root = path.resolve()
    for name in files:
        storage = path / str(name)
        if root not in storage.resolve().parents:
            raise SpecError(f"storage file {name!s} is outside the bag directory", file=str(metadata))
        check_input(storage, "bag file")


def _columns(names: list[str], joints: list[str]) -> list[int] | None:
    """Positions of ``joints`` in a message's ``names``, or None if one is missing."""
    try:
        return [names.index(name) for name in joints]
    except ValueError:
        return None


def _stamps(
    header: np.ndarray, receive: np.ndarray, index: np.ndarray, source: np.ndarray
) -> tuple[np.ndarray, list[str]]:
    """Header stamps (ns), or the receive times where a header stamp is zero or goes backwards.

    "Backwards" is judged per connection (one recorded subscription, in
    receive order); different connections are merged by stamp by the caller.
    """
    zero = np.flatnonzero(header == 0)
    back = np.array([], dtype=int)
    for c in np.unique(source):
        mine = np.flatnonzero(source == c)
        back = np.r_[back, mine[1:][np.diff(header[mine]) < 0]]
    back.sort()
    if not zero.size and not back.size:
        return header, []
    why = (
        f"header stamp zero in {zero.size} message(s) (first: message {index[zero[0]]})"
        if zero.size
        else f"header stamps go backwards at message {index[back[0]]}"
    )
    return receive, [f"{why}: using the receive time the recorder logged for every message of this bag"]
