"""Shared building blocks of the spec models (pydantic v2).

Every section of a spec is a `SpecModel`: frozen, unknown keys refused,
NaN and inf refused, and no boolean where a number is expected (pydantic's
lax mode would read ``kp: true`` as 1.0): every ``float`` in a field's type
is pydantic's `StrictFloat`, which takes an int (``kp: 400``) but neither a
boolean nor a string, and every ``int`` is `Int`: pydantic's lax int (an
integral float such as ``1e3`` is read, ``1.5`` and ``1e23`` are refused
with pydantic's messages) that refuses a boolean (`strict_numbers`). Scalar-or-per-joint settings are typed `PerJoint` and broadcast to
(n,) arrays at construction (`robctl.broadcast.per_joint`).
"""

from __future__ import annotations

import collections.abc
import types
import typing
from typing import Annotated, Any, Union

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, Strict, StrictFloat

__all__ = ["SEED_MAX", "Int", "PerJoint", "Seed", "SpecModel", "strict_numbers"]

SEED_MAX = 2**63 - 1
"""Largest seed: numpy's `SeedSequence` takes any non-negative int, an HDF5 attribute an int64."""


def _refuse_bool(value: Any) -> Any:
    """A boolean is an error; anything else goes on to pydantic's int validation."""
    if isinstance(value, bool):
        raise ValueError("expected a number, not a boolean")  # noqa: TRY004 (pydantic reports ValueError)
    return value


_NO_BOOL = BeforeValidator(_refuse_bool)

#: An integer setting: pydantic's lax int (an integral float is read) without booleans.
Int = Annotated[int, _NO_BOOL]

_STRICT: dict[Any, Any] = {float: StrictFloat, int: Int}
_CONTAINERS = (list, tuple, dict, set, frozenset, collections.abc.Sequence, collections.abc.Mapping)


def strict_numbers(tp: Any) -> Any:
    """The type ``tp`` with every ``float`` as `StrictFloat` and every ``int`` as `Int`.

    Parameters
    ----------
    tp : type or typing form
        A field's annotation (as `pydantic.fields.FieldInfo.annotation` holds it).
        ``Annotated`` metadata (``Field(gt=0)``…), unions, ``Optional`` and the
        built-in containers (``list``, ``tuple`` (with ``...``), ``dict``, sets,
        ``Sequence``, ``Mapping``) are kept and looked into; anything else
        (models, ``Literal``, ``bool``, ``str``, enums) is returned as is, and
        so is an ``Annotated`` type that carries `pydantic.Strict` (a field
        may opt out with ``Annotated[float, Strict(False)]``).

    Returns
    -------
    type or typing form
        ``tp`` itself when it holds no ``float`` or ``int``.
    """
    if tp in _STRICT:
        return _STRICT[tp]
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is Annotated:
        if any(isinstance(m, Strict) or m is _NO_BOOL for m in tp.__metadata__):
            return tp  # decided already: `StrictFloat`, `Int`, or a field's own ``Strict(False)``
        inner = strict_numbers(args[0])
        return tp if inner is args[0] else Annotated[(inner, *tp.__metadata__)]
    if origin in (Union, types.UnionType) or origin in _CONTAINERS:
        new = tuple(a if a is Ellipsis else strict_numbers(a) for a in args)
        if all(a is b for a, b in zip(new, args)):
            return tp
        return Union[new] if origin in (Union, types.UnionType) else origin[new]  # noqa: UP007 (a runtime type)
    return tp


class SpecModel(BaseModel):
    """Base of every spec section: frozen, ``extra="forbid"``, finite numbers, no bool for a number.

    A subclass's numeric fields become strict (`strict_numbers`) when the
    class is created, plugin controllers' parameters included: ``kp: true``
    is an error naming the key ("expected a number, not a boolean",
    `robctl.specio`), ``kp: 400`` is 400.0.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    @classmethod
    def __pydantic_init_subclass__(cls, **kwargs: Any) -> None:
        """Make the class's own ``float`` / ``int`` fields strict and rebuild its validator."""
        super().__pydantic_init_subclass__(**kwargs)
        changed = False
        for field in cls.__pydantic_fields__.values():
            strict = strict_numbers(field.annotation)
            if strict is not field.annotation:
                field.annotation, changed = strict, True
        if changed:
            cls.model_rebuild(force=True)


#: One value for every joint, or one per joint.
PerJoint = float | list[float]

#: A random seed, 0 … `SEED_MAX`.
Seed = Annotated[int, Field(ge=0, le=SEED_MAX)]
