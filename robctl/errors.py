"""Exception types: every error robctl raises on purpose is a `RobctlError`.

User errors are `SpecError` (the CLI maps them to exit code 2); a run file
that cannot be written is `RunWriteError` (exit code 1). The Python API
(`robctl.api`) raises the same errors as the CLI, with the same message.
"""

from __future__ import annotations


class RobctlError(Exception):
    """Base class of every error robctl raises on purpose (bad input, a failed operation).

    ``str(err)`` is the message the CLI prints after ``error:`` (one line per
    problem); the CLI exits with code 2 (bad input) for it, or 1 where a
    subclass says so (`RunWriteError`). Anything else that escapes robctl is a bug.
    """


class SpecError(ValueError, RobctlError):
    """Bad user input: a spec, a data file or a command-line value.

    Parameters
    ----------
    message : str
        What is wrong, in one line.
    path : str, optional
        Dotted key path of the offending field (``controller.kp``).
    file : str, optional
        File the value came from.
    line : int, optional
        1-based line of the value in ``file``.
    errors : list of str, optional
        Every problem, one rendered line each (default: this one).
    """

    def __init__(
        self,
        message: str,
        path: str | None = None,
        file: str | None = None,
        line: int | None = None,
        errors: list[str] | None = None,
    ) -> None:
        self.message = message
        self.path = path
        self.file = file
        self.line = line
        self.errors = errors or [self.render_one(message, path, file, line)]
        super().__init__("\n".join(self.errors))

    @staticmethod
    def render_one(message: str, path: str | None, file: str | None, line: int | None) -> str:
        where = ""
        if file:
            where = f"{file}:{line}: " if line else f"{file}: "
        key = f"{path}: " if path else ""
        return f"{where}{key}{message}"


class RunFileError(SpecError):
    """A file given as a run file that is not a readable one (exit code 2 in the CLI).

    Not HDF5 (a spec, a compressed file...), an HDF5 file without robctl's
    attributes, a malformed run file, one still being written, one of a newer
    layout, or a group the file does not have. The message names the file
    and says what it is instead.
    """


class FaultError(RobctlError):
    """A fault outside the input that stopped the work (exit code 1): the Dask scheduler lost mid-campaign.

    What finished before the fault is kept (run files and their records);
    the message says what was lost and how to continue.
    """


class RunWriteError(RobctlError):
    """A run file could not be written (full disk, I/O error, file-size limit, read-only file system).

    The run is stopped and its partial file removed, so no unreadable file is
    left behind; the message names the file and the system's reason.
    """
