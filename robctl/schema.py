"""Shared building blocks of the spec models (pydantic v2).

Every section of a spec is a `SpecModel`: frozen, unknown keys refused,
NaN and inf refused, and no boolean where a number is expected (pydantic's
lax mode would read ``kp: true`` as 1.0). Scalar-or-per-joint settings are
typed `PerJoint` and broadcast to (n,) arrays at construction
(`robctl.broadcast.per_joint`).
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, GetCoreSchemaHandler
from pydantic_core import CoreSchema, core_schema

SEED_MAX = 2**63 - 1
"""Largest seed: numpy's `SeedSequence` takes any non-negative int, an HDF5 attribute an int64."""


_SCHEMA_KEYS = ("schema", "items_schema", "keys_schema", "values_schema", "lax_schema", "strict_schema")
_SCHEMA_LISTS = ("items_schema", "choices", "steps")


def _refuse_bool(value: Any) -> Any:
    """Before-validator of every number: a boolean is an error, anything else goes on."""
    if isinstance(value, bool):
        raise ValueError("expected a number, not a boolean")  # noqa: TRY004 (pydantic reports ValueError)
    return value


def refuse_bools(schema: CoreSchema, owner: type | None = None) -> CoreSchema:
    """`schema` with every ``float`` and ``int`` schema behind `_refuse_bool`.

    Parameters
    ----------
    schema : pydantic_core.CoreSchema
        A model's core schema (its fields, unions, lists, tuples, defaults,
        validators are followed; a nested model's schema is left to its class).
    owner : type, optional
        The model class `schema` belongs to: a ``model`` schema of another
        class (a nested model) is left to that class.

    Returns
    -------
    CoreSchema
        The same dictionaries, numbers wrapped.
    """
    kind = schema.get("type")
    if kind in ("float", "int"):
        return core_schema.no_info_before_validator_function(_refuse_bool, schema)
    if kind == "model" and schema.get("cls") is not owner:
        return schema
    for key in _SCHEMA_KEYS:
        if isinstance(schema.get(key), dict):
            schema[key] = refuse_bools(schema[key], owner)  # type: ignore[literal-required]
    for key in _SCHEMA_LISTS:
        if isinstance(schema.get(key), list):
            schema[key] = [(refuse_bools(c[0], owner), *c[1:]) if isinstance(c, tuple) else refuse_bools(c, owner)
                           for c in schema[key]]  # type: ignore[literal-required]
    if kind == "tagged-union":
        schema["choices"] = {tag: refuse_bools(c, owner) for tag, c in schema["choices"].items()}  # type: ignore
    if kind == "model-fields":
        for field in schema["fields"].values():  # type: ignore[typeddict-item]
            field["schema"] = refuse_bools(field["schema"], owner)
    return schema


class SpecModel(BaseModel):
    """Base of every spec section: frozen, ``extra="forbid"``, finite numbers, no bool for a number."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    @classmethod
    def __get_pydantic_core_schema__(cls, source: type[BaseModel], handler: GetCoreSchemaHandler) -> CoreSchema:
        """The model's schema with booleans refused wherever a number is expected (`refuse_bools`)."""
        return refuse_bools(handler(source), source)


#: One value for every joint, or one per joint.
PerJoint = float | list[float]

#: A random seed, 0 … `SEED_MAX`.
Seed = Annotated[int, Field(ge=0, le=SEED_MAX)]
