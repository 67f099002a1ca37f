"""Pinocchio's robot collection (the pip package example-robot-data, the optional extra ``robctl[robots]``).

``robot: example-robot-data:NAME`` names one of the fixed-base arms in
`COLLECTION`. The PyPI wheel ships URDFs and meshes only (no Python module):
its ``robots/`` folder is found through the distribution's files; nothing
that builds visual or collision geometry is imported. The URDFs come
without a robctl sidecar: `robctl.robots.collection_sidecar` gives the
defaults.
"""

from __future__ import annotations

import importlib.metadata
from dataclasses import dataclass
from pathlib import Path

from .errors import SpecError
from .robot_spec import COLLECTION_PREFIX
from .urdf import did_you_mean

COLLECTION_DIST = "example-robot-data"
COLLECTION_INSTALL = "pip install 'robctl[robots]' (or pip install example-robot-data)"
COLLECTION_SCALE = 0.1
"""Default uncertainty of a collection robot: ± this fraction on every body parameter ..."""
COLLECTION_PAYLOAD_FRACTION = 0.1
"""... and a payload of 0 to this fraction of the moving mass at the last body's frame origin, kg/kg."""


@dataclass(frozen=True)
class CollectionRobot:
    """One arm of example-robot-data: its URDF (relative to the package's ``robots/``) and defaults."""

    urdf: str
    description: str
    lock: tuple[tuple[str, float], ...] = ()


COLLECTION: dict[str, CollectionRobot] = {
    "panda": CollectionRobot(
        "panda_description/urdf/panda.urdf",
        "Franka Emika Panda, 7 DoF (fingers locked at 0 m)",
        (("panda_finger_joint1", 0.0), ("panda_finger_joint2", 0.0)),
    ),
    "kinova": CollectionRobot(
        "kinova_description/robots/kinova.urdf", "Kinova Jaco 2 j2s6s200, 6 DoF (joints 1, 4, 6 continuous)"
    ),
    "xarm7": CollectionRobot("xarm_description/urdf/xarm7.urdf", "UFactory xArm 7, 7 DoF"),
    "ur3": CollectionRobot("ur_description/urdf/ur3_robot.urdf", "Universal Robots UR3, 6 DoF"),
    "ur5": CollectionRobot("ur_description/urdf/ur5_robot.urdf", "Universal Robots UR5, 6 DoF"),
    "ur10": CollectionRobot("ur_description/urdf/ur10_robot.urdf", "Universal Robots UR10, 6 DoF"),
    "z1": CollectionRobot(
        "z1_description/urdf/z1.urdf", "Unitree Z1, 6 DoF (gripper locked at 0 rad)", (("jointGripper", 0.0),)
    ),
    "so101": CollectionRobot(
        "so_arm_description/urdf/so101.urdf", "SO-ARM101, 5 DoF (gripper locked at 0 rad)", (("gripper", 0.0),)
    ),
    "double_pendulum": CollectionRobot(
        "double_pendulum_description/urdf/double_pendulum.urdf", "double pendulum, 2 DoF"
    ),
    "double_pendulum_continuous": CollectionRobot(
        "double_pendulum_description/urdf/double_pendulum_continuous.urdf", "double pendulum, 2 continuous joints"
    ),
}
"""The fixed-base arms of example-robot-data robctl knows (names as ``example-robot-data:NAME``)."""


def collection_dir() -> Path | None:
    """example-robot-data's ``robots/`` folder, or None where the package is not installed.

    The PyPI wheel ships the data under ``cmeel.prefix/share/example-robot-data``
    (no Python module); a build with the loaders module
    (``example_robot_data``) is found through it too. Nothing is imported
    that builds meshes.
    """
    try:
        dist = importlib.metadata.distribution(COLLECTION_DIST)
    except importlib.metadata.PackageNotFoundError:
        dist = None
    candidates = []
    if dist is not None:
        candidates.append(Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots"))))
    try:
        from example_robot_data.path import EXAMPLE_ROBOT_DATA_MODEL_DIR

        candidates.append(Path(EXAMPLE_ROBOT_DATA_MODEL_DIR))
    except Exception:  # not installed, or a version without that module
        pass
    return next((c for c in candidates if c.is_dir()), None)


def collection_version() -> str | None:
    """The installed example-robot-data version (None: not installed)."""
    try:
        return importlib.metadata.version(COLLECTION_DIST)
    except importlib.metadata.PackageNotFoundError:
        return None


def collection_robots() -> dict[str, str]:
    """``example-robot-data:NAME`` → description of the collection's arms robctl knows (installed or not)."""
    return {COLLECTION_PREFIX + name: entry.description for name, entry in COLLECTION.items()}


def collection_entry(ref: str) -> tuple[str, CollectionRobot, Path]:
    """Name, entry and URDF path of ``example-robot-data:NAME``."""
    name = ref[len(COLLECTION_PREFIX) :]
    if name not in COLLECTION:
        raise SpecError(
            f"unknown robot {ref!r}{did_you_mean(ref, list(collection_robots()))}; Pinocchio's "
            f"collection (example-robot-data) offers: {', '.join(COLLECTION)}",
            path="robot",
        )
    root = collection_dir()
    if root is None:
        raise SpecError(
            f"robot {ref!r} needs Pinocchio's robot collection, which is not installed: {COLLECTION_INSTALL}",
            path="robot",
        )
    path = root / COLLECTION[name].urdf
    if not path.is_file():
        raise SpecError(
            f"robot {ref!r}: {path} is not in the installed example-robot-data {collection_version() or '?'}",
            path="robot",
        )
    return name, COLLECTION[name], path
