"""Plain Python values for JSON and YAML output (numpy → lists and scalars, NaN/inf → None).

The one conversion of robctl's outputs to plain data (``--json``, the fit
report's YAML, the contract's check of ``constants()``, ``robctl compare``'s
values) is pydantic-core's `to_jsonable_python`, with numpy arrays and
scalars handed to it by `_numpy` and non-finite floats written as null.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic_core import to_jsonable_python

__all__ = ["to_plain"]


def _numpy(value: Any) -> Any:
    """The fallback for what pydantic-core does not know: numpy arrays as lists, numpy scalars as Python numbers.

    Raises
    ------
    TypeError
        For anything else (as `json.dumps` would).
    """
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"cannot convert {type(value).__name__} to plain data")


def to_plain(value: Any) -> Any:
    """``value`` as JSON-ready plain Python data.

    Parameters
    ----------
    value : Any
        Dicts, lists, tuples, sets, str (and str enums such as
        `robctl.status.RunStatus`), numbers, bools, None, paths, numpy arrays
        and scalars, pydantic models and dataclasses, nested.

    Returns
    -------
    Any
        Dicts with string keys, lists, str, int, float, bool, None: numpy
        arrays as (nested) lists, numpy scalars as Python numbers, NaN and
        ±inf as None, paths as strings, enums as their values.

    Raises
    ------
    TypeError
        A value of a type that has no plain form.
    """
    return to_jsonable_python(value, fallback=_numpy, inf_nan_mode="null")
