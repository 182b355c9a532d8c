"""A clean stop on SIGINT/SIGTERM, the same for the headless loop, the CLI and the ROS nodes.

The handler only records the signal: the loop that owns the work checks
:attr:`StopRequest.requested` at a safe point (between steps, between messages), so no
exception can land in the middle of a bag write and leave a half-written record. A second
signal raises ``KeyboardInterrupt`` at once, for a loop that is stuck.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopRequest:
    """The signal handler: remembers the first signal, aborts on the second."""

    def __init__(self) -> None:
        self.signum: int | None = None

    @property
    def requested(self) -> bool:
        return self.signum is not None

    def __call__(self, signum: int, frame: FrameType | None) -> None:
        if self.signum is not None:
            raise KeyboardInterrupt
        self.signum = signum


@contextmanager
def stop_on_signals() -> Iterator[StopRequest]:
    """Install a :class:`StopRequest` for SIGINT/SIGTERM while the block runs, then restore.

    Python installs handlers in the main thread only; elsewhere the request is returned but
    never set (the main thread keeps its own handlers).
    """
    stop = StopRequest()
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return
    previous: dict[int, Any] = {}
    try:
        for signum in STOP_SIGNALS:
            previous[signum] = signal.signal(signum, stop)
        yield stop
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)


@contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM raises ``KeyboardInterrupt`` as Ctrl-C does, while the block runs.

    For a loop that only waits (the sweep client waiting on Dask futures): there is no
    half-written record to protect, so the stop can land anywhere and the ``KeyboardInterrupt``
    handler that already serves Ctrl-C does the cleanup. Main thread only, as :func:`stop_on_signals`.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum: int, frame: FrameType | None) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
