"""The ``robot:`` section of a spec: a reference string or a mapping with locked joints.

``robot:`` takes one of

- a string: a bundled robot's name (``planar2``), a URDF (or ``.urdf.xacro``)
  path relative to the spec, or ``example-robot-data:NAME`` for a robot of
  Pinocchio's collection (the optional extra ``robctl[robots]``);
- a mapping `RobotRef`: ``{urdf: PATH}`` or ``{name: NAME}`` (any of the
  string forms but a path), with ``lock: {joint: value, ...}``, joints held at
  a fixed position (rad for revolute, m for prismatic joints) and removed
  from the model by Pinocchio's ``buildReducedModel``. Controllers, the
  uncertainty set and identification see only the other joints.

This module holds only the schema (no Pinocchio import); `robctl.robots`
resolves and builds.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field, model_validator

from .schema import SpecModel

COLLECTION_PREFIX = "example-robot-data:"
"""Prefix of a robot of Pinocchio's collection (``example-robot-data:panda``)."""


class RobotRef(SpecModel):
    """``robot: {urdf: PATH | name: NAME, lock: {joint: value}}``.

    ``lock`` absent keeps the robot's default (Pinocchio's collection locks
    the gripper joints of panda, z1, so100 and so101 at 0); ``lock: {}``
    locks nothing.
    """

    urdf: str | None = Field(None, min_length=1, description="URDF (or .urdf.xacro) path, relative to the spec")
    name: str | None = Field(None, min_length=1, description="bundled robot name or example-robot-data:NAME")
    lock: dict[str, float] | None = Field(
        None, description="joints held fixed at these positions (rad or m), removed from the model"
    )

    @model_validator(mode="after")
    def _one_source(self) -> RobotRef:
        if (self.urdf is None) == (self.name is None):
            raise ValueError("give exactly one of `urdf:` or `name:`")
        return self

    @property
    def source(self) -> str:
        """The URDF path or robot name (the string form without the lock)."""
        return self.urdf if self.urdf is not None else str(self.name)


#: What a spec's ``robot:`` holds.
RobotReference = Annotated[str, Field(min_length=1)] | RobotRef
