"""Atomic output files: reports, plots, identified sets and ``campaign.json``.

Every file robctl writes besides run files (which have their own
``.partial`` protocol, `robctl.runlog`) is written through `atomic_write`:
the content goes to a temporary file in the same directory, which is
flushed, fsynced and renamed over the final name; the directory is then
fsynced so the rename survives a crash. A reader therefore sees the old
file or the complete new one, never a truncated one, and a failed write
(full disk, I/O error, file-size limit) leaves nothing under the final
name: the temporary file is removed and `OutputWriteError` (exit code 1)
names the file and the system's reason.

`check_output_file` is the check before the work: an output path that
exists and is not a regular file (a FIFO, which would block the write
forever, a directory, a device) is refused even with ``--force``
(`SpecError`, exit code 2, naming the option); an existing regular file
only with ``force``.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

from .errors import RunWriteError, SpecError

__all__ = [
    "OutputWriteError",
    "atomic_save",
    "atomic_write",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_output_file",
    "refuse_non_regular",
]


class OutputWriteError(RunWriteError):
    """An output file (report, plot, identified set, ``campaign.json``) could not be written; nothing is left
    under its name (exit code 1)."""


def check_output_file(path: Path, option: str = "--out", force: bool = False) -> Path:
    """Refuse an output path robctl must not write: not a regular file, or (without ``force``) existing.

    Parameters
    ----------
    path : Path
        The file to write.
    option : str
        The option (or key) it came from, for messages.
    force : bool
        Whether an existing regular file may be replaced.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    SpecError
        ``path`` is a directory, FIFO, device or socket (with or without
        ``force``), exists without ``force``, or its directory does not exist.
    """
    path = Path(path)
    if refuse_non_regular(path, option) and not force:
        raise SpecError(f"{path} exists (use --force to overwrite)", path=option)
    if not path.parent.is_dir():
        raise SpecError(f"{path.parent}: no such directory", path=option)
    return path


def refuse_non_regular(path: Path, option: str = "--out") -> bool:
    """Whether ``path`` exists (as a regular file); `SpecError` if it exists as anything else.

    A directory, FIFO (opening it to write blocks until a reader comes),
    device or socket is refused, whatever ``--force`` says.
    """
    try:
        info = os.stat(path)
    except FileNotFoundError:
        return False
    except OSError as err:
        raise SpecError(f"{path}: cannot check the output file: {err.strerror or err}", path=option) from None
    if stat.S_ISDIR(info.st_mode):
        raise SpecError(f"{path} is a directory, not a file to write", path=option)
    if not stat.S_ISREG(info.st_mode):
        raise SpecError(
            f"{path} exists and is not a regular file ({_kind(info.st_mode)}): "
            "robctl writes only regular files, even with --force",
            path=option,
        )
    return True


def _kind(mode: int) -> str:
    kinds = (
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    )
    return next((name for test, name in kinds if test(mode)), "not a regular file")


@contextlib.contextmanager
def atomic_write(path: Path, what: str = "file") -> Iterator[Path]:
    """A temporary path next to ``path``; on a clean exit it is fsynced and renamed to ``path``.

    Parameters
    ----------
    path : Path
        The final name.
    what : str
        What the file is, for messages (``report``, ``plot``).

    Yields
    ------
    Path
        A fresh empty file in ``path``'s directory (``.<name>.<random>.tmp``),
        to be written (and closed) by the caller's block.

    Raises
    ------
    OutputWriteError
        The temporary file could not be created, written (an `OSError` in
        the block), fsynced or renamed; it is removed, and nothing is left
        under ``path`` (a file that was there before is kept).
    SpecError
        ``path`` became a non-regular file meanwhile (`check_output_file`).
    """
    path = Path(path)
    try:
        fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as err:
        raise OutputWriteError(f"cannot write the {what} {path}: {err.strerror or err}") from None
    os.close(fd)
    tmp = Path(name)
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # as open() would create it (mkstemp makes it 0600)
        yield tmp
        _fsync(tmp)
        _refuse_special(path)
        os.replace(tmp, path)
    except OSError as err:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise OutputWriteError(
            f"cannot write the {what} {path}: {err.strerror or err} (nothing was written under that name)"
        ) from None
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    with contextlib.suppress(OSError):  # the rename reaches the disk; some file systems cannot fsync a directory
        _fsync_dir(path.parent)


def atomic_write_text(path: Path, text: str, what: str = "file") -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically (`atomic_write`); returns ``path``."""
    return atomic_write_bytes(path, text.encode("utf-8"), what)


def atomic_write_bytes(path: Path, data: bytes, what: str = "file") -> Path:
    """Write ``data`` to ``path`` atomically (`atomic_write`); returns ``path``."""
    with atomic_write(path, what) as tmp, open(tmp, "wb") as stream:
        stream.write(data)
    return Path(path)


def atomic_save(path: Path, save: Callable[[Path], object], what: str = "file") -> Path:
    """Call ``save(tmp)`` (e.g. ``lambda p: fig.savefig(p, format="png")``) and rename atomically; returns ``path``."""
    with atomic_write(path, what) as tmp:
        save(tmp)
    return Path(path)


def _refuse_special(path: Path) -> None:
    """`SpecError` if ``path`` now exists as something else than a regular file (the rename would replace it)."""
    with contextlib.suppress(FileNotFoundError):
        mode = os.stat(path).st_mode
        if not stat.S_ISREG(mode):
            raise SpecError(f"{path} exists and is not a regular file ({_kind(mode)})", path=str(path))


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_dir(directory: Path) -> None:
    fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
