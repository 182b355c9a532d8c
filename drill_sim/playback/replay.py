"""Replaying a recording with its original timing, the ROS-free part: what to send, and when.

:class:`Recording` opens a bag and lists its topics with the QoS they were recorded with
(reliability, durability, depth; the config topic is always transient-local, so a late
subscriber still gets it) and yields the raw CDR messages in log-time order. :class:`Pacer`
releases them at ``start + (log_time − first log time) / rate`` of the wall clock and tracks
how late each one was. :mod:`drill_sim.ros.player` puts the two on ROS 2 publishers
(``drill-sim replay``). Every failure to read is a one-line :class:`~drill_sim.io.errors.BagError`.
A drill_sim topic is listed with at least the QoS the node offers on it (:mod:`drill_sim.io.topics`):
a bag recorded before ``drill/state`` was recorded as transient-local still replays to our
controllers, whose transient-local subscription a volatile publisher could not match.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

from rosbags.highlevel import AnyReader

from drill_sim.io import topics as t
from drill_sim.io.errors import BagError
from drill_sim.io.reader import resolve_bag

#: (fully-qualified topic name, log time [ns], CDR bytes) of one recorded message.
RawMessage = tuple[str, int, bytes]


@dataclass(frozen=True)
class RecordedTopic:
    """A topic of a recording and the QoS its publisher offered."""

    name: str  # fully-qualified, as in the bag
    msgtype: str
    count: int  # messages recorded
    reliable: bool
    latched: bool  # transient-local durability
    depth: int  # history depth for the replaying publisher


@dataclass(frozen=True)
class ReplayStats:
    published: int
    topics: list[str]
    skipped: list[str]  # topics whose message type is not installed
    lateness_max: float  # [s] worst wall-clock lateness of a publish vs its target
    duration: float  # [s] wall time of the replay (after the delay)
    stopped: bool  # stopped early by ``should_stop``


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def _recorded_topic(conn: Any) -> RecordedTopic:
    profiles = getattr(getattr(conn, "ext", None), "offered_qos_profiles", None) or []
    reliable, latched, depth = True, False, 100
    if profiles:
        q = profiles[0]
        reliable = getattr(q.reliability, "name", "RELIABLE") != "BEST_EFFORT"
        latched = getattr(q.durability, "name", "") == "TRANSIENT_LOCAL"
        depth = max(int(getattr(q, "depth", 10) or 10), 10) if latched else 100
    name = conn.topic.strip("/")
    for topic in t.ALL_TOPICS:
        if topic.latched and not latched and (name == topic.name or name.endswith("/" + topic.name)):
            latched, depth = True, max(depth, topic.depth)
    return RecordedTopic(conn.topic, conn.msgtype, int(getattr(conn, "msgcount", 0) or 0), reliable, latched, depth)


class Recording:
    """An open recording: its topics and its messages. A context manager (or call :meth:`close`)."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path: Path = resolve_bag(path)
        try:
            self._reader = AnyReader([self.path])
            self._reader.open()
        except Exception as exc:  # noqa: BLE001 - any failure to open is one line
            raise BagError(f"{self.path}: cannot open recording ({_one_line(exc)}); if it was cut short try "
                           f"`drill-sim bag recover {self.path}`") from None
        if not self._reader.connections:
            self.close()
            raise BagError(f"{self.path}: recording holds no topics")

    def topics(self, wanted: Iterable[str] | None = None) -> list[RecordedTopic]:
        """The recorded topics, or those named in ``wanted`` (relative or qualified names)."""
        names = None if wanted is None else {name.strip("/") for name in wanted}
        present = {c.topic.strip("/") for c in self._reader.connections}
        if names is not None and names - present:
            raise BagError(f"{self.path}: topics not in recording: {', '.join(sorted(names - present))}")
        found: dict[str, RecordedTopic] = {}
        for conn in self._reader.connections:
            if (names is None or conn.topic.strip("/") in names) and conn.topic not in found:
                found[conn.topic] = _recorded_topic(conn)
        return list(found.values())

    def messages(self, topics: Iterable[RecordedTopic]) -> Iterator[RawMessage]:
        """The messages of ``topics`` in log-time order; a cut file ends them with a BagError."""
        names = {topic.name for topic in topics}
        conns = [c for c in self._reader.connections if c.topic in names]
        published = 0
        stream = self._reader.messages(connections=conns)
        while True:
            try:
                conn, timestamp, data = next(stream)
            except StopIteration:
                return
            except Exception as exc:  # noqa: BLE001 - a cut file ends the replay with one line
                raise BagError(f"{self.path}: truncated or corrupt recording after {published} messages "
                               f"({_one_line(exc)})") from None
            published += 1
            yield conn.topic, int(timestamp), bytes(data)

    def close(self) -> None:
        self._reader.close()

    def __enter__(self) -> Recording:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


class Pacer:
    """Releases messages on the wall clock: the first at once, each later one ``Δt_log / rate`` after it.

    While waiting it asks ``should_stop`` at least every 50 ms; a stop ends the stream
    (:attr:`stopped`). ``clock``/``sleep`` are the wall clock (replaceable in tests).
    """

    POLL_S = 0.05

    def __init__(self, rate: float, should_stop: Callable[[], bool] | None = None,
                 clock: Callable[[], float] = time.monotonic, sleep: Callable[[float], None] = time.sleep) -> None:
        if not rate > 0:
            raise BagError(f"--rate {rate}: must be positive")
        self.rate = rate
        self._should_stop = should_stop or (lambda: False)
        self._clock, self._sleep = clock, sleep
        self.start: float | None = None  # wall time of the first message
        self.lateness_max = 0.0  # [s]
        self.stopped = False

    def paced(self, messages: Iterable[RawMessage]) -> Iterator[RawMessage]:
        first_ns: int | None = None
        for message in messages:
            if first_ns is None:
                first_ns, self.start = message[1], self._clock()
            assert self.start is not None
            target = self.start + (message[1] - first_ns) * 1e-9 / self.rate
            while (now := self._clock()) < target and not self._should_stop():
                self._sleep(min(target - now, self.POLL_S))
            if self._should_stop():
                self.stopped = True
                return
            self.lateness_max = max(self.lateness_max, self._clock() - target)
            yield message

    @property
    def elapsed(self) -> float:
        """Wall seconds since the first message (0 before it)."""
        return 0.0 if self.start is None else self._clock() - self.start
