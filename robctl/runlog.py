"""The HDF5 run file (docs/architecture.md, "The run file"). Only module importing h5py.

Layout: root attributes (``robctl_version``, ``layout_version``,
``spec_yaml``, ``spec_sha256``, ``seed``, ``created``, ``complete``,
``status``, ``wall_time_s``...), time series ``/time`` (N,), ``/q`` (N,
n)…, ``/controller/<signal>``, ``/perturbation/{true,lower,upper}``, each
with a CF ``units`` attribute, and attribute-only groups ``/plant``,
``/nominal``, ``/uncertainty``, ``/summary`` (a matrix attribute such as
``/uncertainty/generators`` is stored flattened, row-major, with its shape in
``<name>_shape``, since NetCDF attributes are 1-D; `read_run` gives the
matrix).

Layout versions. The root attribute ``layout_version`` (an integer,
`LAYOUT_VERSION`) says which layout a file has, so readers branch on it
(`RunData.layout`) and not on the robctl version that wrote it:

- **1**: no dimension scales (not NetCDF-4), a ``unit`` attribute per
  series, matrix attributes stored 2-D. Written by robctl 0.1 before run
  files were NetCDF-4; such files have no ``layout_version``.
- **2**: dimension scales ``time`` and ``joint``, CF ``units``, flattened
  matrix attributes with ``<name>_shape``; flags (``/saturated``, the root
  ``complete``, ``/plant`` ``in_set``...) stored as HDF5 booleans (an enum
  that ``ncdump`` and netCDF-C hide). Files of robctl 0.1 written after the
  NetCDF-4 change have this layout but no attribute yet: a file without
  ``layout_version`` is layout 2 when ``/time`` is a dimension scale, else 1.
- **3**: today's layout, described here: layout 2 readable by every NetCDF
  tool. Flags are ``int8``: the series ``/saturated`` with CF
  ``flag_values = [0, 1]`` and ``flag_meanings``, a flag attribute (root
  ``complete``, ``/plant`` ``in_set``, ``/summary`` ``plant_in_set``...) as
  0/1, its name listed in the attribute ``robctl_flags`` of its group (or
  the root), so `read_run` gives ``bool`` again. The root has
  ``Conventions = "CF-1.10"``. Every ``units`` parses with UDUNITS
  (`udunits_parseable`): a signal whose unit is free text ("s/rad per N*m",
  a plugin's "‖Yᵀσ‖ (mixed units)") has no ``units`` but ``long_name``
  ``"<signal> [<text>]"`` and the text in ``robctl_units``. A per-joint
  series of a robot with prismatic and revolute joints has each joint's
  unit in ``joint_units`` (one string per joint, rad / m, N*m / N...) and no
  single ``units``; the root attribute ``joint_types`` (only for robots with
  a prismatic joint) gives each joint's URDF type.

A file of a later layout than `LAYOUT_VERSION` is refused (`RunFileError`)
rather than misread. `read_run` reads layouts 1, 2 and 3 alike: booleans
and 0/1 flags both read as ``bool``, a unit from ``units``, ``robctl_units``
or (layout 1) ``unit``.

The file is also NetCDF-4: ``/time`` is the (unlimited) dimension ``time``
and ``/joint`` (the URDF joint names) the dimension ``joint``, attached as
HDF5 dimension scales to every series; other axes of controller signals get
a netCDF dimension-only scale ``<signal>_dim<i>`` next to the signal. So
``xarray.open_dataset(path, engine="h5netcdf")`` gives labelled dimensions
(``group="controller"`` and ``group="perturbation"`` for the groups), and
``ncdump -h`` reads the file.

The file is written as ``<name>.h5.partial`` with rows flushed in blocks,
and renamed to ``<name>.h5`` when the run ends — whatever its status — so an
interrupted or diverged run leaves a readable file with ``complete = False``.
An existing file is never overwritten.

Write failures (full disk, I/O error, file-size limit) never reach HDF5:
the library writes through `GuardedFile`, which records the first failed
write and drops the later ones, so HDF5's state stays consistent and the
file closes cleanly. The writer then removes the partial file, which may be
inconsistent on disk, and raises `RunWriteError`: a run file on disk is
always readable. While it is written, the partial file holds an exclusive
lock: `read_run` says that it is still being written.

The constants, `Series`, `unique_path` and the h5py-free attribute helpers
live in `robctl.runfile_layout`; every name there is re-exported here.
"""

from __future__ import annotations

import contextlib
import errno
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from . import __version__
from .cf import UNITS_TEXT_ATTR, cf_unit_attrs, udunits_parseable  # noqa: F401  (udunits_parseable re-exported)
from .errors import RunFileError, RunWriteError, SpecError
from .limits import format_size
from .paths import check_input_file, describe_file
from .runfile_io import UNWRITABLE, GuardedFile, being_written, is_lock_error
from .runfile_layout import (
    CHUNK_ROWS,
    CONVENTIONS,
    FLAG_DTYPE,  # noqa: F401  (re-exported)
    FLAGS_ATTR,
    JOINT_DIM,
    LAYOUT_VERSION,
    MAX_DECLARED_SLACK,
    MAX_EXPANSION,
    MAX_JOINTS,
    MAX_RUN_FILE_BYTES,
    NETCDF_DIMENSION_ONLY,
    REQUIRED_ATTRS,
    REQUIRED_SERIES,
    SATURATED_MEANINGS,  # noqa: F401  (re-exported)
    SHAPE_SUFFIX,
    TIME_DIM,
    Series,
    _py,
    _short,
    _unflatten,
    unique_path,
)
from .status import FINISHED, RunStatus


class RunWriter:
    """Writes one run: preallocated row buffers, block flushes, atomic finish.

    Parameters
    ----------
    path : Path
        Final file name (made unique if taken).
    n_samples : int
        Rows to expect (buffers are allocated once).
    series : dict of str to Series
        Logged time series by HDF5 path (``q``, ``controller/rho_norm``).
    attrs : dict
        Root attributes known at the start (``robctl_version`` and
        ``layout_version`` are added if missing).
    groups : dict of str to dict
        Attribute-only groups (``plant``, ``nominal``, ``uncertainty``...).
    joint_names : sequence of str, optional
        The robot's joints: the ``joint`` coordinate (an axis of length n is
        dimension ``joint``); without them, no ``joint`` dimension.
    """

    def __init__(
        self,
        path: Path,
        n_samples: int,
        series: dict[str, Series],
        attrs: dict[str, Any],
        groups: dict[str, dict[str, Any]],
        joint_names: Sequence[str] = (),
    ) -> None:
        self.path = unique_path(_output_dir(path))
        self.partial = self.path.with_name(self.path.name + ".partial")
        self.buffers = {name: np.zeros((n_samples, *s.shape), dtype=s.dtype) for name, s in series.items()}
        self.flushed = 0
        self.io = GuardedFile.create(self.partial)
        self.file = h5py.File(self.io, "w")
        self._set_attrs(
            self.file,
            {
                "robctl_version": __version__,
                "layout_version": LAYOUT_VERSION,
                "Conventions": CONVENTIONS,
                **attrs,
                "complete": False,
                "status": "running",
            },
        )
        for group, group_attrs in groups.items():
            self.write_group(group, group_attrs)
        for name, s in series.items():
            chunk_rows = max(1, min(n_samples, CHUNK_ROWS))
            ds = self.file.create_dataset(
                name,
                shape=(0, *s.shape),
                maxshape=(None, *s.shape),
                dtype=s.dtype,
                chunks=(chunk_rows, *s.shape),
                compression="gzip",
                compression_opts=4,
                shuffle=True,
            )
            _series_attrs(ds, name, s)
        label_dimensions(self.file, joint_names)
        self.file.flush()
        self._check("create")

    def write_group(self, group: str, group_attrs: dict[str, Any]) -> None:
        """Create (or extend) an attribute-only group."""
        g = self.file[group] if group in self.file else self.file.create_group(group, track_order=True)
        self._set_attrs(g, group_attrs)

    @staticmethod
    def _set_attrs(obj: Any, values: dict[str, Any]) -> None:
        """Set attributes (flags as int8 0/1 listed in `FLAGS_ATTR`; matrices flattened with ``<name>_shape``)."""
        flags = list(_py(obj.attrs.get(FLAGS_ATTR, [])) or [])
        for key, value in values.items():
            if isinstance(value, (bool, np.bool_)):
                flags += [key] if key not in flags else []
            value = _attr(value)
            if isinstance(value, np.ndarray) and value.ndim > 1:  # NetCDF attributes are 1-D
                obj.attrs[key + SHAPE_SUFFIX] = np.array(value.shape, dtype=np.int64)
                value = value.ravel()
            obj.attrs[key] = value
        if flags:
            obj.attrs[FLAGS_ATTR] = np.array(flags, dtype=h5py.string_dtype())

    def flush(self, upto: int) -> None:
        """Write buffered rows [flushed, upto) to the file and flush it."""
        if upto <= self.flushed:
            return
        for name, buf in self.buffers.items():
            ds = self.file[name]
            ds.resize(upto, axis=0)
            ds[self.flushed : upto] = buf[self.flushed : upto]
        self.flushed = upto
        self.file.flush()
        self._check("write")

    def finish(self, status: str, n_rows: int, attrs: dict[str, Any], summary: dict[str, Any]) -> Path:
        """Flush ``n_rows`` rows, set status and summary, close, rename; returns the path.

        Raises `RunWriteError` (the partial file removed) if any of it fails to reach the disk.
        """
        self.flush(n_rows)
        self.write_group("summary", summary)
        self._set_attrs(self.file, {**attrs, "status": status, "complete": status == RunStatus.OK})
        self.file.close()
        self._check("finish")
        self.io.close()
        return self._publish()

    def abort(self, status: str, n_rows: int, attrs: dict[str, Any]) -> Path:
        """Close after an error: rows so far, ``complete = False``; `RunWriteError` if that fails to reach the disk."""
        try:
            self.flush(n_rows)
            self._set_attrs(self.file, {**attrs, "status": status, "complete": False})
        finally:
            self.file.close()
        self._check("finish")
        self.io.close()
        return self._publish()

    def discard(self) -> str:
        """Close without keeping anything; returns what became of the partial file (for messages)."""
        with contextlib.suppress(OSError, RuntimeError):  # HDF5's complaint after a dropped write: the file goes
            self.file.close()
        self.io.close()
        return self._remove_partial()

    def _remove_partial(self) -> str:
        try:
            self.partial.unlink(missing_ok=True)
        except OSError as err:  # e.g. the file system turned read-only
            return f"the partial file could not be removed: {err.strerror or err}; do not use it"
        return "the partial file was removed"

    def _check(self, doing: str) -> None:
        """Raise `RunWriteError`, after discarding the file, if a write has failed."""
        err = self.io.error
        if err is not None:
            note = self.discard()
            raise RunWriteError(f"cannot {doing} run file {self.partial}: {err.strerror or err} ({note})")

    def _publish(self) -> Path:
        final = unique_path(self.path, reserved=self.partial)
        try:
            os.link(self.partial, final)  # fails rather than overwrite
        except OSError as err:
            note = self._remove_partial()
            raise RunWriteError(f"cannot name run file {final}: {err.strerror or err} ({note})") from None
        with contextlib.suppress(OSError):  # the run file is complete under its final name either way
            os.unlink(self.partial)
        self.path = final
        return final


def _output_dir(path: Path) -> Path:
    """``path``, after creating its directory; `SpecError` (``--out``) if it cannot hold files."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        message = f"cannot create the output directory {path.parent}: {err.strerror or err}"
        if err.errno in UNWRITABLE | {errno.EEXIST, errno.ENOENT}:  # a file in the way, a pseudo file system
            raise SpecError(message, path="--out") from None
        raise RunWriteError(message) from None
    if not os.access(path.parent, os.W_OK | os.X_OK):
        raise SpecError(f"{path.parent}: output directory is not writable", path="--out")
    return path


def label_dimensions(f: h5py.File, joint_names: Sequence[str]) -> None:
    """Make ``/time`` and a new ``/joint`` dimension scales and attach them (and per-signal ones) to every series.

    ``/time`` must exist; an axis of length ``len(joint_names)`` after the
    first (time) is ``joint``, any other axis a dimension-only scale.
    """
    datasets: list[h5py.Dataset] = []
    f.visititems(lambda _, obj: datasets.append(obj) if isinstance(obj, h5py.Dataset) else None)
    time = f[TIME_DIM]
    time.make_scale(TIME_DIM)
    joint = None
    if joint_names:
        joint = f.create_dataset(JOINT_DIM, data=np.array(list(joint_names), dtype=h5py.string_dtype()))
        joint.attrs["long_name"] = "joint name (URDF)"
        joint.attrs["units"] = ""  # text: no unit, but every dataset has the attribute
        joint.make_scale(JOINT_DIM)
    for ds in datasets:
        if ds.name == "/" + TIME_DIM:
            continue
        ds.dims[0].attach_scale(time)
        for axis, size in enumerate(ds.shape[1:], start=1):
            if joint is not None and axis == 1 and size == len(joint_names):
                ds.dims[axis].attach_scale(joint)
            else:
                ds.dims[axis].attach_scale(_dimension_only(ds, axis, size))


def _dimension_only(ds: h5py.Dataset, axis: int, size: int) -> h5py.Dataset:
    """A netCDF dimension-only scale ``<signal>_dim<axis>`` next to ``ds``."""
    scale = ds.parent.create_dataset(f"{ds.name.rsplit('/', 1)[-1]}_dim{axis}", shape=(size,), dtype="f4")
    scale.make_scale(f"{NETCDF_DIMENSION_ONLY}{size:10d}")
    scale.attrs["units"] = ""  # an index: no unit
    return scale


def _series_attrs(ds: h5py.Dataset, name: str, s: Series) -> None:
    """A series' CF attributes: ``units`` (or free text in ``long_name``), per-joint units, flag values."""
    if s.flag_meanings:
        ds.attrs["units"] = s.unit
        ds.attrs["flag_values"] = np.arange(len(s.flag_meanings), dtype=np.int8)
        ds.attrs["flag_meanings"] = " ".join(s.flag_meanings)
        return
    if s.joint_units:  # a prismatic and a revolute joint: no one unit
        ds.attrs["long_name"] = f"{name.rsplit('/', 1)[-1]} (units per joint: joint_units)"
        ds.attrs["joint_units"] = np.array(list(s.joint_units), dtype=h5py.string_dtype())
        return
    for key, value in cf_unit_attrs(name, s.unit).items():
        ds.attrs[key] = value


def _attr(value: Any) -> Any:
    """An HDF5-storable form of an attribute value (a flag as int8 0/1: netCDF-C hides HDF5 booleans)."""
    if value is None:
        return "none"
    if isinstance(value, (bool, np.bool_)):
        return np.int8(bool(value))
    if isinstance(value, str):
        return str(value)  # a str subclass (a RunStatus) as plain text: h5py stores exact str only
    if isinstance(value, (list, tuple)) and value and all(isinstance(v, str) for v in value):
        return np.array(value, dtype=h5py.string_dtype())
    if isinstance(value, (list, tuple)):
        return np.asarray(value, dtype=float)
    if isinstance(value, dict):
        import json

        return json.dumps(value, default=float)
    return value


# -- reading ----------------------------------------------------------------------


@dataclass
class RunData:
    """A run file read back: root attributes, groups' attributes, series (on request), every series' unit."""

    path: Path
    attrs: dict[str, Any]
    groups: dict[str, dict[str, Any]]
    series: dict[str, np.ndarray]
    units: dict[str, str] = field(default_factory=dict)
    """Every series' unit: ``units`` (a mixed per-joint series: its distinct units, ``"rad, m"``)."""
    layout: int = LAYOUT_VERSION
    """The file's layout version (module docstring): 1 without dimension scales, 2 NetCDF-4."""
    abandoned: bool = False
    """The file says ``running`` but no robctl writes it: its writer was killed (``status`` then reads
    ``interrupted``, with a ``reason``)."""

    joint_units: dict[str, list[str]] = field(default_factory=dict)
    """Per-joint units of the series whose joints differ (prismatic and revolute joints, layout 3)."""

    @property
    def joint_types(self) -> list[str]:
        """Each joint's URDF type (``revolute`` where the file does not say: rotational robots, old files)."""
        types = self.attrs.get("joint_types")
        n = int(self.attrs.get("n_joints", 0) or 0)
        return list(types) if isinstance(types, list) and len(types) == n else ["revolute"] * n

    @property
    def labelled(self) -> bool:
        """Whether the file has NetCDF dimension scales (layout 2 and later)."""
        return self.layout >= 2

    @property
    def summary(self) -> dict[str, Any]:
        """The ``/summary`` attributes (metrics)."""
        return self.groups.get("summary", {})


def read_run(path: Path, series: bool | list[str] = False) -> RunData:
    """Read a run file; ``series=True`` loads every time series, a list loads those.

    Parameters
    ----------
    path : Path
        The run file (``.h5``).
    series : bool or list of str
        Which time series to load: none, all, or these HDF5 paths (``q``,
        ``controller/rho_norm``).

    Returns
    -------
    RunData
        Root and group attributes, the requested series, every series' unit
        and the file's layout version.

    Raises
    ------
    RunFileError
        A file that is not a readable robctl run file (exit code 2 in the
        CLI), saying what it is: not HDF5 (a spec, a compressed file, text),
        an HDF5 file without robctl's attributes, still being written (a live
        ``.partial``), of a later layout than `LAYOUT_VERSION`, without a root
        attribute of `REQUIRED_ATTRS`, without a requested series of
        `REQUIRED_SERIES` or with one of another length than ``/time``.
    SpecError
        Missing, or no regular file (a FIFO would block the open forever).
    """
    check_input_file(path, MAX_RUN_FILE_BYTES, "run file")
    busy = RunFileError(
        "still being written by a running robctl (its file is complete when the run ends)", file=str(path)
    )
    if being_written(Path(path)):
        raise busy
    try:
        f = h5py.File(path, "r")
    except OSError as err:
        if is_lock_error(err):
            raise busy from None
        raise RunFileError(f"not a robctl run file: {describe_file(Path(path))}", file=str(path)) from None
    with f:
        if "robctl_version" not in f.attrs:
            raise RunFileError("not a robctl run file (an HDF5 file without robctl's attributes)", file=str(path))
        _check_links(f, Path(path))
        layout = _layout(f)
        if layout > LAYOUT_VERSION:
            raise RunFileError(
                f"a run file of layout {layout}, written by robctl {_py(f.attrs['robctl_version'])}: "
                f"this robctl ({__version__}) reads layouts up to {LAYOUT_VERSION}; upgrade robctl",
                file=str(path),
            )
        missing = [key for key in REQUIRED_ATTRS if key not in f.attrs]
        if missing:
            raise RunFileError(f"malformed robctl run file (no root attribute {', '.join(missing)})", file=str(path))
        attrs = _flags_as_bool({k: _py(v) for k, v in f.attrs.items()})
        _check_layout(f, Path(path), attrs)
        groups: dict[str, dict[str, Any]] = {}
        data: dict[str, np.ndarray] = {}
        units: dict[str, str] = {}
        joint_units: dict[str, list[str]] = {}

        def visit(name: str, obj: Any) -> None:
            if isinstance(obj, h5py.Group) and len(obj.attrs):
                groups[name] = _unflatten(_flags_as_bool({k: _py(v) for k, v in obj.attrs.items()}), Path(path), name)
            elif isinstance(obj, h5py.Dataset) and not _is_dimension(obj, name):
                a = obj.attrs
                per_joint = _py(a["joint_units"]) if "joint_units" in a else None
                if isinstance(per_joint, list):
                    joint_units[name] = [str(u) for u in per_joint]
                    units[name] = ", ".join(dict.fromkeys(joint_units[name]))
                else:
                    units[name] = str(_py(a.get("units", a.get(UNITS_TEXT_ATTR, a.get("unit", "")))))
                if series is True or (series and name in series):
                    data[name] = obj[()]
                    if "flag_values" in a:
                        data[name] = data[name] != 0  # read as bool, like the boolean-era files

        f.visititems(visit)
    _check_series(Path(path), data, series)
    abandoned = attrs.get("status") == "running"  # not locked (checked above): its writer is gone
    if abandoned:
        attrs["status"] = RunStatus.INTERRUPTED.value
        attrs.setdefault("reason", "the robctl writing this file was killed before it could finish it")
    return RunData(Path(path), attrs, groups, data, units, layout, abandoned, joint_units)


def finished_run(path: Path, spec_sha256: str) -> RunData | None:
    """``path`` read (attributes only) if it is a finished run of the run spec with this sha256, else None.

    Finished: status in `robctl.status.FINISHED` with its summary written,
    and complete when ``ok`` (a resume keeps such a file: rerunning the same
    resolved spec reproduces it). Anything else (another spec, an
    interrupted or unreadable file, a live ``.partial``) is None.
    """
    try:
        run = read_run(path)
    except (RunFileError, SpecError, OSError):
        return None
    status = run.attrs.get("status")
    if run.attrs.get("spec_sha256") != spec_sha256 or status not in FINISHED or "summary" not in run.groups:
        return None
    return run if status != RunStatus.OK or run.attrs.get("complete") else None


def _flags_as_bool(attrs: dict[str, Any]) -> dict[str, Any]:
    """Attributes with the flags `FLAGS_ATTR` lists (int8 0/1, layout 3) as ``bool``, the list itself dropped."""
    flags = attrs.pop(FLAGS_ATTR, None)
    for key in flags if isinstance(flags, list) else []:
        if key in attrs and isinstance(attrs[key], (int, np.integer, bool)):
            attrs[key] = bool(attrs[key])
    return attrs


def _check_layout(f: h5py.File, path: Path, attrs: dict[str, Any]) -> None:
    """`RunFileError` unless the file's structure is one robctl writes, checked before any data is read.

    Refused: an external or soft link (following one may open any file, a
    FIFO included, and block), a virtual dataset (its sources are other
    files), a dataset of another dtype than numbers or flags (or text, for
    dimension scales), an ``n_joints`` that is not an integer in
    [1, `MAX_JOINTS`], a required series whose shape is not ``(N,)`` for
    ``/time`` or ``(N, n_joints)`` (N = the rows of ``/time``), another
    series whose rows are not N, and more declared data than the file can
    hold (`MAX_EXPANSION`, `MAX_DECLARED_SLACK`).
    """

    def refuse(message: str) -> RunFileError:
        return RunFileError(f"malformed robctl run file ({message})", file=str(path))

    n_joints = attrs.get("n_joints")
    if isinstance(n_joints, bool) or not isinstance(n_joints, (int, np.integer)) or not 1 <= n_joints <= MAX_JOINTS:
        raise refuse(f"root attribute n_joints is {_short(n_joints)}, not a joint count from 1 to {MAX_JOINTS}")
    datasets: list[tuple[str, h5py.Dataset]] = []
    f.visititems(lambda name, obj: datasets.append((name, obj)) if isinstance(obj, h5py.Dataset) else None)
    rows = None
    if TIME_DIM in f and isinstance(f[TIME_DIM], h5py.Dataset):
        time_shape = f[TIME_DIM].shape
        if time_shape is None or len(time_shape) != 1:
            raise refuse(f"/{TIME_DIM} has shape {time_shape}, not (N,)")
        rows = time_shape[0]
    declared = 0
    for name, ds in datasets:
        if ds.is_virtual:
            raise refuse(f"/{name} is a virtual dataset (its data are in other files); run files have none")
        shape = ds.shape or ()
        kind = ds.dtype.kind
        dimension = _is_dimension(ds, name)
        if kind not in "fiub" and not (dimension and kind in "OSU"):
            raise refuse(f"/{name} has dtype {ds.dtype}, not numbers")
        if rows is not None and not dimension and name != TIME_DIM and (not shape or shape[0] != rows):
            raise refuse(f"/{name} has {shape[0] if shape else 0} rows, /{TIME_DIM} {rows}")
        if name in REQUIRED_SERIES and name != TIME_DIM and shape[1:] != (n_joints,):
            raise refuse(f"/{name} has shape {shape}, not ({rows}, {n_joints}) for n_joints = {n_joints}")
        declared += int(np.prod(shape, dtype=object)) * ds.dtype.itemsize
    size = os.stat(path).st_size
    if declared > MAX_EXPANSION * size + MAX_DECLARED_SLACK:
        raise refuse(
            f"its datasets declare {format_size(declared)} of data, more than a file of {format_size(size)} can hold"
        )


def _check_links(f: h5py.File, path: Path) -> None:
    """`RunFileError` if the file has an external or soft link (read before anything follows one)."""
    links: list[tuple[str, Any]] = []
    f.visititems_links(lambda name, link: links.append((name, link)) if len(links) < 100_000 else True)
    for name, link in links:
        if isinstance(link, h5py.ExternalLink):
            raise RunFileError(
                f"malformed robctl run file (/{name} is an external link to {link.filename}:"
                f"{link.path}; run files have no links, and robctl does not follow one)",
                file=str(path),
            )
        if isinstance(link, h5py.SoftLink):
            raise RunFileError(
                f"malformed robctl run file (/{name} is a soft link to {link.path}; run files have no links)",
                file=str(path),
            )


def run_spec_data(run: RunData) -> dict[str, Any]:
    """The run's resolved spec (root attribute ``spec_yaml``), parsed with the bounded loader.

    Parameters
    ----------
    run : RunData
        From `read_run`.

    Returns
    -------
    dict
        The spec as plain data; ``{}`` without a ``spec_yaml`` or when it is no mapping.

    Raises
    ------
    RunFileError
        ``spec_yaml`` is not YAML, or past the loader's bounds (an alias
        bomb, nesting deeper than `robctl.yamlio.MAX_DEPTH`): naming the file
        and the attribute. `yaml.safe_load` would expand a bomb without limit.
    """
    from .yamlio import load_yaml_text

    text = str(run.attrs.get("spec_yaml", ""))
    if not text.strip():
        return {}
    try:
        data, _ = load_yaml_text(text, f"{run.path} (spec_yaml)")
    except SpecError as err:
        raise RunFileError(
            f"malformed robctl run file (root attribute spec_yaml: {err.message})", file=str(run.path), line=err.line
        ) from None
    return data if isinstance(data, dict) else {}


def _layout(f: h5py.File) -> int:
    """The file's ``layout_version``; without it (robctl 0.1), 2 if ``/time`` is a dimension scale, else 1."""
    if "layout_version" in f.attrs:
        return int(_py(f.attrs["layout_version"]))
    return 2 if TIME_DIM in f and _py(f[TIME_DIM].attrs.get("CLASS", "")) == "DIMENSION_SCALE" else 1


def _is_dimension(ds: h5py.Dataset, name: str) -> bool:
    """Whether ``ds`` is a dimension scale other than ``time`` (``joint``, dimension-only scales)."""
    return name != TIME_DIM and _py(ds.attrs.get("CLASS", "")) == "DIMENSION_SCALE"


def _check_series(path: Path, data: dict[str, np.ndarray], requested: bool | list[str]) -> None:
    """`RunFileError` if a requested required series is missing or a series' length is not ``/time``'s."""
    wanted = REQUIRED_SERIES if requested is True else [s for s in requested or [] if s in REQUIRED_SERIES]
    missing = [name for name in wanted if name not in data]
    if missing:
        raise RunFileError(f"malformed robctl run file (no dataset /{', /'.join(missing)})", file=str(path))
    rows = len(data["time"]) if "time" in data else None
    for name in REQUIRED_SERIES:
        values = data.get(name)
        if rows is not None and values is not None and (values.ndim == 0 or len(values) != rows):
            raise RunFileError(
                f"malformed robctl run file (/{name} has {len(values) if values.ndim else 0} rows, /time {rows})",
                file=str(path),
            )
