"""SIGINT and SIGTERM as a stop request: a run ends between samples, its file finished.

While `stop_on_signals` is active, Ctrl-C (SIGINT) and SIGTERM set a flag
instead of raising or killing the process. The simulator checks the flag
once per sample and ends the run as ``interrupted``, so the run file is
finished with the rows so far (a KeyboardInterrupt raised at an arbitrary
bytecode could tear a row, and SIGTERM's default action would leave a
``.partial`` marked ``running``). The runner checks it between controllers
and starts no further controller once it is set.

Handlers are process-wide and can only be installed from the main thread;
elsewhere (e.g. Dask worker threads) the flag is never set by a signal.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

#: The signals that stop a run, and their names in the run's ``reason``.
STOP_SIGNALS = {signal.SIGINT: "SIGINT", signal.SIGTERM: "SIGTERM"}


class StopRequest:
    """Set once a stop signal arrived; `reason` says which."""

    def __init__(self) -> None:
        self._event = threading.Event()
        self.signal_name = ""

    def set(self, signal_name: str) -> None:
        """Request a stop (the first signal's name is kept)."""
        if not self._event.is_set():
            self.signal_name = signal_name
            self._event.set()

    def is_set(self) -> bool:
        """Whether a stop was requested."""
        return self._event.is_set()

    @property
    def reason(self) -> str:
        """The run's ``reason`` text: ``interrupted (SIGINT)``."""
        return f"interrupted ({self.signal_name})" if self.signal_name else "interrupted"


@contextmanager
def stop_on_signals(stop: StopRequest | None = None) -> Iterator[StopRequest]:
    """While active, SIGINT and SIGTERM set the yielded `StopRequest` (``stop``, or a new one).

    The previous handlers are restored on exit. Outside the main thread no
    handler is installed.
    """
    stop = stop or StopRequest()
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return
    previous = {sig: signal.signal(sig, lambda *_, _n=name: stop.set(_n)) for sig, name in STOP_SIGNALS.items()}
    try:
        yield stop
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


@contextmanager
def sigterm_as_keyboard_interrupt() -> Iterator[None]:
    """While active, SIGTERM raises KeyboardInterrupt, as Ctrl-C does (main thread only).

    For the parts of a command that hold no open run file (loading, building),
    so that SIGTERM there ends robctl as Ctrl-C does instead of killing it;
    `stop_on_signals` takes over while a run file is open.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_keyboard_interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _raise_keyboard_interrupt(*_: object) -> None:
    raise KeyboardInterrupt
