"""The run file's bytes: a file object that shields HDF5 from write failures, and the writer's lock.

`robctl.runlog` (the only module importing h5py) writes run files through
`GuardedFile` and asks `being_written` / `is_lock_error` whether a file is
still locked by its writer. Moved out of `robctl.runlog` unchanged.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
from pathlib import Path
from typing import Any

from .errors import RunWriteError, SpecError

#: errno values that mean "this directory cannot take files": a bad ``--out``, not a failed write.
UNWRITABLE = {errno.EACCES, errno.EPERM, errno.EROFS, errno.ENOTDIR}


class GuardedFile:
    """The run file as HDF5 writes it (h5py's file-object driver), shielding HDF5 from write failures.

    Reads, seeks and writes go to an unbuffered file opened exclusively
    (``x``) and locked with ``flock`` (HDF5 readers cannot open it). The first
    failed write, truncate or flush is kept in `error`; it and every later
    write are then reported to HDF5 as done, so HDF5 never meets an error
    it cannot recover from (it would leave the file open and crash at exit).
    """

    def __init__(self, raw: Any) -> None:
        self.raw = raw
        self.error: OSError | None = None

    @classmethod
    def create(cls, path: Path) -> GuardedFile:
        """Create ``path`` (never overwriting) and lock it.

        `SpecError` if the directory refuses, else `RunWriteError`.
        """
        try:
            raw = open(path, "x+b", buffering=0)
        except OSError as err:
            if err.errno in UNWRITABLE:
                raise SpecError(f"cannot create {path}: {err.strerror or err}", path="--out") from None
            raise RunWriteError(f"cannot create run file {path}: {err.strerror or err}") from None
        with contextlib.suppress(OSError):  # a file system without locks: readers then see a partial file
            fcntl.flock(raw.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        return cls(raw)

    def seek(self, offset: int, whence: int = 0) -> int:
        return self.raw.seek(offset, whence)

    def tell(self) -> int:
        return self.raw.tell()

    def readinto(self, buffer: Any) -> int:
        return self.raw.readinto(buffer)

    def read(self, size: int = -1) -> bytes:
        return self.raw.read(size)

    def write(self, data: Any) -> int:
        view = memoryview(data).cast("B")
        size = len(view)
        while self.error is None and len(view):
            try:
                view = view[self.raw.write(view) :]  # an unbuffered write may be short
            except OSError as err:
                self.error = err
        return size

    def truncate(self, size: int | None = None) -> int:
        if self.error is None:
            try:
                return self.raw.truncate(size)
            except OSError as err:
                self.error = err
        return self.raw.tell() if size is None else size

    def flush(self) -> None:
        return None  # unbuffered: every write went to the OS already

    def close(self) -> None:
        """Close (and unlock) the file."""
        self.raw.close()


def being_written(path: Path) -> bool:
    """Whether a `RunWriter` holds the file's lock (whatever HDF5's own file locking is set to)."""
    try:
        with open(path, "rb") as f:
            fcntl.flock(f.fileno(), fcntl.LOCK_SH | fcntl.LOCK_NB)  # released when f closes
    except BlockingIOError:
        return True
    except OSError:  # missing, unreadable, no locks: h5py's open says what is wrong
        return False
    return False


def is_lock_error(err: OSError) -> bool:
    """Whether opening failed because a writer holds the file's lock.

    HDF5 says ``unable to lock file``; a truncated file's ``sblock`` (superblock) message is no lock error.
    """
    return err.errno in (errno.EAGAIN, errno.EWOULDBLOCK) or "unable to lock file" in str(err).lower()
