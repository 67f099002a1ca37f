"""The run file's names, limits and h5py-free helpers (`robctl.runlog` documents the layout, writes and reads it).

Constants of the layout (dimensions, flag encoding, required attributes and
series, read limits), `Series` (what a logged series is), `unique_path` (a
name that overwrites nothing) and the attribute helpers the writer and reader
share. `robctl.runlog` re-exports every name here; it is the only module
importing h5py, so this one stays free of it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .errors import RunFileError
from .paths import INPUT_LIMITS

LAYOUT_VERSION = 3
"""The run-file layout this robctl writes (root attribute ``layout_version``; `robctl.runlog` defines each)."""

MAX_RUN_FILE_BYTES = INPUT_LIMITS["run"].max_bytes
"""Largest run file read (1 TiB: a guard against devices, not a limit on real runs)."""

MAX_JOINTS = 1024
"""Most joints a run file may declare (``n_joints``; the bundled robots have at most 7)."""

MAX_EXPANSION = 1100
"""Most bytes of data a run file may declare per byte it holds (gzip cannot compress more than 1032:1).

A run file's datasets are written whole, so what they declare is what
they hold, compressed. A file declaring more (chunked datasets of 2²⁸ rows
never written, in a file of 136 kB) is refused before anything is read.
"""

MAX_DECLARED_SLACK = 64 * 2**20
"""Bytes a run file may declare beyond `MAX_EXPANSION` times its size (small files, unwritten scales)."""

#: Rows per HDF5 chunk of a time series (writers should flush whole chunks).
CHUNK_ROWS = 4096

TIME_DIM, JOINT_DIM = "time", "joint"
"""The NetCDF dimensions every series uses (the root datasets of these names are their scales)."""
SHAPE_SUFFIX = "_shape"
"""An attribute ``<name>_shape`` gives the shape of the matrix stored flattened (row-major) in ``<name>``."""
NETCDF_DIMENSION_ONLY = "This is a netCDF dimension but not a netCDF variable."
"""NAME of a scale that is only a dimension (netCDF-C's convention, followed by the length in %10d)."""


CONVENTIONS = "CF-1.10"
"""The root attribute ``Conventions`` (layout 3)."""

FLAG_DTYPE = "i1"
"""Dtype of a flag series (int8 0/1 with CF ``flag_values``/``flag_meanings``: netCDF-C hides HDF5 booleans)."""

SATURATED_MEANINGS = ("not_saturated", "saturated")
"""CF ``flag_meanings`` of ``/saturated`` (values 0, 1)."""

FLAGS_ATTR = "robctl_flags"
"""Attribute listing a group's (or the root's) flag attributes, stored 0/1 and read back as ``bool``."""


#: Root attributes every run file has from its first flush (readers rely on them).
REQUIRED_ATTRS = ("status", "complete", "controller", "n_joints")
#: Series every run file has; the others (controller signals, bounds, motors) depend on the run.
REQUIRED_SERIES = (
    "time",
    "q",
    "dq",
    "q_des",
    "dq_des",
    "ddq_des",
    "tau",
    "tau_command",
    "saturated",
    "disturbance",
    "q_meas",
    "dq_meas",
    "tau_meas",
)


@dataclass(frozen=True)
class Series:
    """A logged time series.

    Attributes
    ----------
    shape : tuple of int
        Per-sample shape.
    unit : str
        Its unit (UDUNITS where it can be; free text goes to ``long_name``: `cf_unit_attrs`).
    dtype : str
        ``"f8"``, or `FLAG_DTYPE` for flags.
    joint_units : tuple of str
        Per-joint units where they differ across joints (a robot with prismatic and revolute joints); empty
        when ``unit`` holds for every joint.
    flag_meanings : tuple of str
        CF ``flag_meanings`` of a flag series (values 0, 1, ...); empty for data.
    """

    shape: tuple[int, ...]
    unit: str
    dtype: str = "f8"
    joint_units: tuple[str, ...] = ()
    flag_meanings: tuple[str, ...] = ()


def unique_path(path: Path, reserved: Path | None = None) -> Path:
    """``path``, or ``stem-1.h5``, ``stem-2.h5``… if taken (nothing is overwritten).

    A name is taken when the file or its ``.partial`` exists (``reserved``,
    the caller's own partial file, does not count).
    """
    candidate, i = path, 0

    def taken(p: Path) -> bool:
        partial = p.with_name(p.name + ".partial")
        return p.exists() or (partial.exists() and partial != reserved)

    while taken(candidate):
        i += 1
        candidate = path.with_name(f"{path.stem}-{i}{path.suffix}")
    return candidate


def _py(value: Any) -> Any:
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "OSU":
            return [v.decode() if isinstance(v, bytes) else str(v) for v in value.tolist()]
        return value
    if isinstance(value, np.generic):
        return value.item()
    return value


def _short(value: Any) -> str:
    """A value for a message, cut to 40 characters."""
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _unflatten(attrs: dict[str, Any], path: Path | None = None, group: str = "") -> dict[str, Any]:
    """Group attributes with every flattened matrix (``<name>_shape`` present) reshaped.

    `RunFileError` (naming the file and ``group/key``) if a ``<name>_shape``
    is not a list of non-negative integers whose product is the size of ``<name>``.
    """
    for key in [k for k in attrs if k.endswith(SHAPE_SUFFIX) and k[: -len(SHAPE_SUFFIX)] in attrs]:
        name = key[: -len(SHAPE_SUFFIX)]
        shape, value = attrs.pop(key), attrs[name]
        try:
            dims = tuple(int(x) for x in np.atleast_1d(np.asarray(shape)).tolist())
            if any(d < 0 for d in dims) or len(dims) > 8:
                raise ValueError
            attrs[name] = np.reshape(np.asarray(value), dims)
        except (TypeError, ValueError, OverflowError):
            raise RunFileError(
                f"malformed robctl run file (/{group} attribute {key} = {_short(shape)} is not "
                f"the shape of {name}, {np.size(value)} values)",
                file=str(path) if path else None,
            ) from None
    return attrs
