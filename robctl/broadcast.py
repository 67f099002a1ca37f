"""Scalar-or-per-joint settings broadcast to (n,) arrays once, at construction.

(robosuite's ``nums2array``; the house convention for scalar-or-per-joint settings.)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from .errors import SpecError

Interval = tuple[float, float]
#: One ``[lo, hi]`` for every joint or one per joint (`per_joint_intervals`).
PerJointInterval = Interval | list[Interval]


def per_joint(value: float | Sequence[float], n: int, name: str) -> np.ndarray:
    """``value`` as an (n,) float array; one value is repeated for every joint.

    Raises `SpecError` naming ``name`` when a list has the wrong length.
    """
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.size == 1:
        return np.full(n, float(arr[0]))
    if arr.shape != (n,):
        raise SpecError(f"expected one value or {n} values (one per joint), got {arr.size}", path=name)
    return arr.copy()


def positive_per_joint(
    values: Mapping[str, float | Sequence[float]], n: int, *, allow_zero: bool = False
) -> list[np.ndarray]:
    """Gains as (n,) arrays (`per_joint`), each checked positive (non-negative with ``allow_zero``).

    Parameters
    ----------
    values : mapping of str to float or sequence of float
        Key path (the parameter's name) → scalar or per-joint value.
    n : int
        Number of joints.
    allow_zero : bool
        Accept zero entries.

    Returns
    -------
    list of ndarray, shape (n,)
        In the order of ``values``.

    Raises
    ------
    SpecError
        Every value is broadcast first (a wrong length raises there, in
        order); then the first gain with an entry ≤ 0 (< 0 with
        ``allow_zero``) raises "gains must be positive" ("… non-negative")
        naming its key.
    """
    gains = [per_joint(value, n, name) for name, value in values.items()]
    for name, gain in zip(values, gains):
        if np.any(gain < 0) if allow_zero else np.any(gain <= 0):
            raise SpecError("gains must be non-negative" if allow_zero else "gains must be positive", path=name)
    return gains


def non_negative_values(value: float | Sequence[float], size: int, name: str, what: str) -> np.ndarray:
    """One value or ``size`` values, all ≥ 0, as a (size,) float array.

    Raises `SpecError` "<name> needs one non-negative value or <size> (one
    per <what>)" naming ``name`` otherwise.
    """
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.size not in (1, size) or np.any(arr < 0):
        raise SpecError(f"{name} needs one non-negative value or {size} (one per {what})", path=name)
    return np.broadcast_to(arr, (size,)).copy()


def per_joint_intervals(value: PerJointInterval, n: int, path: str) -> np.ndarray:
    """One ``[lo, hi]`` for every joint or one per joint, as an (n, 2) array.

    Raises `SpecError` naming ``path`` for another shape or an interval
    with lo > hi.
    """
    arr = np.asarray(value, dtype=float)
    if arr.shape == (2,):
        arr = np.tile(arr, (n, 1))
    if arr.shape != (n, 2):
        raise SpecError(f"expected one [lo, hi] or {n} of them (one per joint)", path=path)
    if np.any(arr[:, 0] > arr[:, 1]):
        raise SpecError("an interval has its lower bound above its upper bound", path=path)
    return arr
