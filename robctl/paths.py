"""The file-system boundary: files robctl reads, names and folders it writes.

* `INPUT_LIMITS`, `check_input`, `read_input`: the one table of the input
  files robctl reads (spec, URDF, CSV, run file, bag, ``campaign.json``,
  uncertainty YAML), each kind with its size cap, and the one check every
  reader goes through: a regular file (after links) under the cap.
* `check_input_file`: a file robctl reads (a spec, a sidecar, a trajectory
  CSV) must be a regular file under a size cap. A device, FIFO or folder is
  refused from `os.stat` alone, before it is opened: reading ``/dev/zero``
  never ends and opening a FIFO blocks.
* `safe_filename`: the one function that turns user strings (spec name,
  controller label, sweep values) into a file-name part. The result has no
  path separator and is never ``.`` or ``..``, so ``out_dir / name`` stays
  inside ``out_dir``.
* `check_output_dir`: ``--out`` must be, or be creatable as, a folder robctl
  can write in (a read-only, device or regular-file ``--out`` is refused).
* `describe_file`: what a file given as a run file is when it is not one
  (a spec, a gzip archive, a truncated HDF5 file), for messages.
"""

from __future__ import annotations

import os
import re
import stat
import tempfile
from dataclasses import dataclass
from pathlib import Path

from .errors import SpecError

MAX_NAME_CHARS = 100
"""Longest name part `safe_filename` returns (file systems allow 255 bytes)."""

_UNSAFE = re.compile(r"[^A-Za-z0-9_.=+,-]+")


@dataclass(frozen=True)
class InputKind:
    """One kind of input file: what messages call it and how large it may be.

    Attributes
    ----------
    what : str
        Its name in messages (``identification CSV``).
    max_bytes : int
        Size cap, bytes (checked from ``os.stat`` before the file is opened,
        and again while it is read).
    max_rows : int, optional
        Row cap of a CSV (data rows, header excluded).
    """

    what: str
    max_bytes: int
    max_rows: int | None = None


MAX_CSV_ROWS_ENV = "ROBCTL_MAX_CSV_ROWS"
"""Environment variable raising (or lowering) the row cap of identification CSVs."""

DEFAULT_MAX_CSV_ROWS = 5_000_000
"""Rows an identification CSV may have by default: 83 min at 1 kHz, about 0.6 GB of float64 for 7 joints."""

INPUT_LIMITS: dict[str, InputKind] = {
    "yaml": InputKind("YAML file", 4 * 2**20),  # specs, sidecars, uncertainty sets, structures
    "spec": InputKind("spec", 4 * 2**20),
    "uncertainty": InputKind("stored uncertainty set", 4 * 2**20),
    "bag metadata": InputKind("bag metadata.yaml", 4 * 2**20),
    "urdf": InputKind("URDF", 32 * 2**20),
    "trajectory": InputKind("trajectory file", 64 * 2**20),
    "csv": InputKind("data CSV", 2 * 2**30, DEFAULT_MAX_CSV_ROWS),
    "campaign": InputKind("campaign file", 256 * 2**20),
    "run": InputKind("run file", 2**40),  # what is read is bounded by runlog's shape checks
    "bag file": InputKind("bag storage file", 2**40),  # read message by message
}
"""Every kind of input file robctl reads and its caps: the one table of input limits (README lists it)."""


def max_csv_rows() -> int:
    """The row cap of identification CSVs: `DEFAULT_MAX_CSV_ROWS`, or ``$ROBCTL_MAX_CSV_ROWS``.

    Raises
    ------
    SpecError
        The variable is set but not a positive integer.
    """
    raw = os.environ.get(MAX_CSV_ROWS_ENV)
    if raw is None or not raw.strip():
        return DEFAULT_MAX_CSV_ROWS
    try:
        value = float(raw)  # 10000000 or 1e7
    except ValueError:
        value = 0.0
    if not (value == value and value < 2**62) or value != int(value):  # NaN, inf, 2.5
        value = 0.0
    value = int(value)
    if value <= 0:
        raise SpecError(f"{raw!r} is not a positive number of rows", path=MAX_CSV_ROWS_ENV)
    return value


def check_input(path: Path, kind: str, key: str | None = None) -> int:
    """Refuse anything but a regular file (links followed) within `kind`'s cap; return its size, bytes.

    Parameters
    ----------
    path : Path
        The file to read.
    kind : str
        A key of `INPUT_LIMITS` (``csv``, ``urdf``, ``bag metadata``...).
    key : str, optional
        The spec key or option that named the file (as for `check_input_file`).

    Raises
    ------
    SpecError
        As `check_input_file`.
    """
    limit = INPUT_LIMITS[kind]
    return check_input_file(path, limit.max_bytes, limit.what, key)


def read_input(path: Path, kind: str) -> bytes:
    """The bytes of an input file of `kind` (see `check_input`), read with the cap enforced."""
    limit = INPUT_LIMITS[kind]
    return read_input_bytes(path, limit.max_bytes, limit.what)


def check_input_file(path: Path, max_bytes: int, what: str = "file", key: str | None = None) -> int:
    """Refuse anything but a regular file of at most `max_bytes`; return its size.

    Parameters
    ----------
    path : Path
        The file to read.
    max_bytes : int
        Size cap, bytes.
    what : str
        What the file is, for messages (``spec``, ``trajectory file``).
    key : str, optional
        The spec key that named the file (``trajectory.file``): the error is
        then ``<path>: <message>`` on that key, so the spec's line is added.

    Returns
    -------
    int
        The size, bytes.

    Raises
    ------
    SpecError
        Not found, a folder, a device, FIFO or socket, or larger than the cap
        (``file`` is set to `path`, unless `key` is given).
    """

    def refuse(message: str) -> SpecError:
        return SpecError(f"{path}: {message}", path=key) if key else SpecError(message, file=str(path))

    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise refuse(f"cannot read the {what}: file not found" if key else "file not found") from None
    except OSError as err:
        raise refuse(f"cannot read file: {err.strerror}") from None
    if stat.S_ISDIR(info.st_mode):
        raise refuse(f"is a directory, not a {what}")
    if not stat.S_ISREG(info.st_mode):
        raise refuse(f"not a regular file ({_file_kind(info.st_mode)}): a {what} must be a file on disk")
    if info.st_size > max_bytes:
        raise refuse(f"{info.st_size} bytes: larger than the {format_bytes(max_bytes)} a {what} may have")
    return info.st_size


def _file_kind(mode: int) -> str:
    """``a FIFO``, ``a character device``... for a non-regular file mode."""
    kinds = (
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    )
    return next((name for test, name in kinds if test(mode)), "not a regular file")


def read_input_bytes(path: Path, max_bytes: int, what: str = "file") -> bytes:
    """The bytes of a regular file of at most `max_bytes` (see `check_input_file`).

    The read itself stops after ``max_bytes + 1`` bytes, so a file that grows
    after the check is refused too.
    """
    check_input_file(path, max_bytes, what)
    try:
        with open(path, "rb") as stream:
            data = stream.read(max_bytes + 1)
    except OSError as err:
        raise SpecError(f"cannot read file: {err.strerror}", file=str(path)) from None
    if len(data) > max_bytes:
        raise SpecError(f"larger than the {format_bytes(max_bytes)} a {what} may have", file=str(path))
    return data


def format_bytes(size: int) -> str:
    """``4 MiB``, ``2 GiB``, ``1 TiB``: a size cap in the largest binary unit that divides it (else bytes)."""
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if size >= scale and size % scale == 0:
            return f"{size // scale} {unit}"
    return f"{size} bytes"


def safe_filename(text: str, fallback: str = "unnamed") -> str:
    """A file-name part made from a user string: ``[A-Za-z0-9_.=+,-]`` only, never ``.``/``..``.

    Parameters
    ----------
    text : str
        A spec name, controller label or sweep setting (``kp=100``).
    fallback : str
        Returned when nothing usable is left (``"/../"``).

    Returns
    -------
    str
        Runs of other characters (``/``, spaces, ``\\``, non-ASCII...) become
        one ``_``; leading dots and underscores are dropped (no hidden
        files, no ``..``); at most `MAX_NAME_CHARS` characters.

    Examples
    --------
    >>> safe_filename("/../../x")
    'x'
    >>> safe_filename("pd (kp=100, kd=10)")
    'pd_kp=100,_kd=10'
    """
    name = _UNSAFE.sub("_", str(text)).lstrip("._")[:MAX_NAME_CHARS].rstrip("._")
    return name or fallback


def check_output_dir(path: Path, option: str = "--out") -> Path:
    """Create `path` if needed and check robctl can write files in it.

    Parameters
    ----------
    path : Path
        The output folder.
    option : str
        The command-line option it came from, for messages.

    Returns
    -------
    Path
        `path`, now an existing writable folder.

    Raises
    ------
    SpecError
        It is a file or device, cannot be created, or is not writable
        (read-only file system, permissions): tried with a real temporary file.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise SpecError(f"{path} exists and is not a directory", path=option)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise SpecError(f"cannot create {path}: {err.strerror}", path=option) from None
    try:
        with tempfile.TemporaryFile(dir=path, prefix=".robctl-probe-"):
            pass
    except OSError as err:
        raise SpecError(f"cannot write in {path}: {err.strerror}", path=option) from None
    return path


#: File signatures `describe_file` recognises (first bytes → what the file is).
_SIGNATURES = {
    b"\x1f\x8b": "a gzip-compressed file (decompress it first: gunzip)",
    b"PK\x03\x04": "a zip archive",
    b"CDF\x01": "a NetCDF-3 file",
    b"CDF\x02": "a NetCDF-3 file",
    b"\x89PNG": "a PNG image",
    b"%PDF": "a PDF document",
}


def describe_file(path: Path) -> str:
    """What a file that h5py cannot open is, for messages: ``a YAML spec (run it with robctl run)``.

    Parameters
    ----------
    path : Path
        A regular file.

    Returns
    -------
    str
        The kind of file, from its first bytes and, for text, its suffix
        (``.yaml``/``.yml``: a spec or uncertainty file, ``.csv``, ``.json``).
    """
    try:
        with open(path, "rb") as stream:
            head = stream.read(4096)
    except OSError as err:
        return f"unreadable ({err.strerror or err})"
    if head.startswith(b"\x89HDF"):
        return "a damaged or truncated HDF5 file"
    for signature, kind in _SIGNATURES.items():
        if head.startswith(signature):
            return kind
    if not head:
        return "an empty file"
    try:
        head.decode("utf-8")
    except UnicodeDecodeError as err:
        if err.start < len(head) - 4:  # not just a character cut at the end of the block
            return "not an HDF5 file (binary data)"
    suffix = path.suffix.lower()
    if suffix in (".yaml", ".yml"):
        return "a YAML file (a spec? run it with robctl run, or robctl.run)"
    if suffix == ".csv":
        return "a CSV file (measured data? robctl identify reads it)"
    if suffix == ".json":
        return "a JSON file (campaign.json? robctl report reads a campaign folder)"
    return "a text file, not an HDF5 file"
