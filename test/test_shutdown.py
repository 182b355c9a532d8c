"""The one stop-signal helper: the first SIGINT/SIGTERM asks for a stop, the second aborts."""

from __future__ import annotations

import os
import signal
import threading

import pytest

from drill_sim.shutdown import STOP_SIGNALS, stop_on_signals


def _handlers() -> list[object]:
    return [signal.getsignal(s) for s in STOP_SIGNALS]


def test_a_signal_sets_the_request_a_second_one_aborts_and_handlers_come_back() -> None:
    before = _handlers()
    with stop_on_signals() as stop:
        assert not stop.requested and _handlers() == [stop, stop]
        os.kill(os.getpid(), signal.SIGTERM)
        assert stop.requested and stop.signum == signal.SIGTERM
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
    assert _handlers() == before


def test_handlers_come_back_after_an_exception_too() -> None:
    before = _handlers()
    with pytest.raises(RuntimeError, match="boom"), stop_on_signals():
        raise RuntimeError("boom")
    assert _handlers() == before


def test_outside_the_main_thread_nothing_is_installed() -> None:
    before, seen = _handlers(), []

    def worker() -> None:
        with stop_on_signals() as stop:
            seen.append((stop.requested, _handlers()))

    thread = threading.Thread(target=worker)
    thread.start()
    thread.join()
    assert seen == [(False, before)]
