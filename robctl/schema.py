"""Shared building blocks of the spec models (pydantic v2).

Every section of a spec is a `SpecModel`: frozen, unknown keys refused,
NaN and inf refused. Scalar-or-per-joint settings are typed `PerJoint` and
broadcast to (n,) arrays at construction (`robctl.broadcast.per_joint`).
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class SpecModel(BaseModel):
    """Base of every spec section: frozen, ``extra="forbid"``, finite numbers only."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


#: One value for every joint, or one per joint.
PerJoint = float | list[float]
