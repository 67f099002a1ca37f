"""Exception types. User errors are `SpecError`; the CLI maps them to exit code 2."""

from __future__ import annotations


class RobctlError(Exception):
    """Base class of every error robctl raises on purpose."""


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
    """

    def __init__(self, message: str, path: str | None = None,
                 file: str | None = None, line: int | None = None,
                 errors: list[str] | None = None) -> None:
        self.message = message
        self.path = path
        self.file = file
        self.line = line
        self.errors = errors or [self.render_one(message, path, file, line)]
        super().__init__("\n".join(self.errors))

    @staticmethod
    def render_one(message: str, path: str | None, file: str | None,
                   line: int | None) -> str:
        where = ""
        if file:
            where = f"{file}:{line}: " if line else f"{file}: "
        key = f"{path}: " if path else ""
        return f"{where}{key}{message}"


class RunWriteError(RobctlError):
    """A run file could not be written (full disk, I/O error, file-size limit, read-only file system).

    The run is stopped and its partial file removed, so no unreadable file is
    left behind; the message names the file and the system's reason.
    """
