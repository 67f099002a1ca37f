"""The HDF5 run file (DESIGN.md, "Interfaces other tools rely on"). Only module importing h5py.

Layout: root attributes (``robctl_version``, ``spec_yaml``, ``spec_sha256``,
``seed``, ``created``, ``complete``, ``status``, ``wall_time_s``...), time
series ``/time`` (N,), ``/q`` (N, n)…, ``/controller/<signal>``,
``/perturbation/{true,lower,upper}``, each with a ``unit`` attribute, and
attribute-only groups ``/plant``, ``/nominal``, ``/uncertainty``,
``/summary``.

The file is written as ``<name>.h5.partial`` with rows flushed in blocks,
and renamed to ``<name>.h5`` when the run ends — whatever its status — so an
interrupted or diverged run leaves a readable file with ``complete = False``.
An existing file is never overwritten.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from . import __version__
from .paths import check_input_file

MAX_RUN_FILE_BYTES = 2**40
"""Largest run file read (1 TiB: a guard against devices, not a limit on real runs)."""

#: Rows per HDF5 chunk of a time series (writers should flush whole chunks).
CHUNK_ROWS = 4096


@dataclass(frozen=True)
class Series:
    """A logged time series: per-sample shape and unit."""

    shape: tuple[int, ...]
    unit: str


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
        Root attributes known at the start (``robctl_version`` is added if missing).
    groups : dict of str to dict
        Attribute-only groups (``plant``, ``nominal``, ``uncertainty``...).
    """

    def __init__(self, path: Path, n_samples: int, series: dict[str, Series],
                 attrs: dict[str, Any], groups: dict[str, dict[str, Any]]) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = unique_path(path)
        self.partial = self.path.with_name(self.path.name + ".partial")
        self.buffers = {name: np.zeros((n_samples, *s.shape)) for name, s in series.items()}
        self.flushed = 0
        self.file = h5py.File(self.partial, "x")
        for key, value in {"robctl_version": __version__, **attrs, "complete": False, "status": "running"}.items():
            self.file.attrs[key] = _attr(value)
        for group, group_attrs in groups.items():
            self.write_group(group, group_attrs)
        for name, s in series.items():
            chunk_rows = max(1, min(n_samples, CHUNK_ROWS))
            ds = self.file.create_dataset(name, shape=(0, *s.shape), maxshape=(None, *s.shape),
                                          dtype="f8", chunks=(chunk_rows, *s.shape),
                                          compression="gzip", compression_opts=4, shuffle=True)
            ds.attrs["unit"] = s.unit
        self.file.flush()

    def write_group(self, group: str, group_attrs: dict[str, Any]) -> None:
        """Create (or extend) an attribute-only group."""
        g = self.file[group] if group in self.file else self.file.create_group(group, track_order=True)
        for key, value in group_attrs.items():
            g.attrs[key] = _attr(value)

    def flush(self, upto: int) -> None:
        """Write buffered rows [flushed, upto) to the file and flush it."""
        if upto <= self.flushed:
            return
        for name, buf in self.buffers.items():
            ds = self.file[name]
            ds.resize(upto, axis=0)
            ds[self.flushed:upto] = buf[self.flushed:upto]
        self.flushed = upto
        self.file.flush()

    def finish(self, status: str, n_rows: int, attrs: dict[str, Any],
               summary: dict[str, Any]) -> Path:
        """Flush ``n_rows`` rows, set status and summary, close, rename; returns the path."""
        self.flush(n_rows)
        self.write_group("summary", summary)
        for key, value in attrs.items():
            self.file.attrs[key] = _attr(value)
        self.file.attrs["status"] = status
        self.file.attrs["complete"] = status == "ok"
        self.file.close()
        return self._publish()

    def abort(self, status: str, n_rows: int, attrs: dict[str, Any]) -> Path:
        """Best-effort close after an error: rows so far, ``complete = False``."""
        try:
            self.flush(n_rows)
            for key, value in {**attrs, "status": status, "complete": False}.items():
                self.file.attrs[key] = _attr(value)
        finally:
            self.file.close()
        return self._publish()

    def _publish(self) -> Path:
        final = unique_path(self.path, reserved=self.partial)
        os.link(self.partial, final)  # fails rather than overwrite
        os.unlink(self.partial)
        self.path = final
        return final


def _attr(value: Any) -> Any:
    """An HDF5-storable form of an attribute value."""
    if value is None:
        return "none"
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
    """A run file read back: root attributes, groups' attributes, series (on request)."""

    path: Path
    attrs: dict[str, Any]
    groups: dict[str, dict[str, Any]]
    series: dict[str, np.ndarray]

    @property
    def summary(self) -> dict[str, Any]:
        """The ``/summary`` attributes (metrics)."""
        return self.groups.get("summary", {})


def read_run(path: Path, series: bool | list[str] = False) -> RunData:
    """Read a run file; ``series=True`` loads every time series, a list loads those.

    Raises `FileNotFoundError` (exit code 2 in the CLI) for a file that is not
    a readable robctl run file, `SpecError` for one that is no regular file (a
    FIFO would block the open forever).
    """
    check_input_file(path, MAX_RUN_FILE_BYTES, "run file")
    try:
        f = h5py.File(path, "r")
    except OSError as err:
        raise FileNotFoundError(f"{path}: not a readable robctl run file ({err})") from None
    with f:
        if "robctl_version" not in f.attrs:
            raise FileNotFoundError(f"{path}: not a robctl run file (an HDF5 file without robctl's attributes)")
        attrs = {k: _py(v) for k, v in f.attrs.items()}
        groups: dict[str, dict[str, Any]] = {}
        data: dict[str, np.ndarray] = {}

        def visit(name: str, obj: Any) -> None:
            if isinstance(obj, h5py.Group) and len(obj.attrs):
                groups[name] = {k: _py(v) for k, v in obj.attrs.items()}
            elif isinstance(obj, h5py.Dataset) and (series is True or (series and name in series)):
                data[name] = obj[()]

        f.visititems(visit)
    return RunData(Path(path), attrs, groups, data)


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
