"""Command subscriptions: validate, apply, record, and tell the node a command arrived.

A command published by a Foxglove client on the live server (``foxglove_port``) takes the same
path, :meth:`CommandInputs.receive`, so it is validated, recorded and counted alike.

Validation is the simulator's (:class:`~drill_sim.errors.CommandError` for NaN, inf,
negative or out-of-limit values): a refused command leaves the last valid one in force and
logs a warning naming the topic and the value, throttled per topic (a controller that
streams NaN at 1 kHz must not flood the log; the count of suppressed warnings is in the next
one and in ``diagnostics``). Every message is recorded as received, refused ones included,
stamped with the simulated time at which it arrived: the bag then shows what the controller
actually sent.

No command is dropped silently. The queue holds :data:`QUEUE_DEPTH` messages per topic (one
second of a 1 kHz controller), and each callback drains everything already queued on its
topic (rclpy's executor takes one message per wait, ~1 ms here, so one message per callback
caps a node near 1 kHz, and the fast-mode loop at one per publish period). What is lost all
the same is counted two ways: gaps in each publisher's sequence numbers (a reliable KEEP_LAST
writer that overruns the queue skips samples without DDS calling it a loss), and rclpy's
``message_lost`` event (samples the middleware reports lost, e.g. from best-effort
publishers). Both are in ``diagnostics`` (``commands_lost``, ``commands_lost_dds``) and so in
the bag.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from typing import Any

from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64

from drill_sim.errors import CommandError
from drill_sim.io import topics as t
from drill_sim.io.recorder import BagRecorder
from drill_sim.stepping.simulator import Simulator

WARN_INTERVAL_S = 2.0  # wall seconds between warnings per topic
QUEUE_DEPTH = 1000  # messages per command topic: 1 s of a 1 kHz controller
DRAIN_LIMIT = 10_000  # most queued messages one callback takes (the queue holds far fewer)


class _Throttle:
    """At most one message per ``interval`` wall seconds; counts what it swallowed."""

    def __init__(self, interval: float) -> None:
        self.interval = interval
        self._last = -float("inf")
        self.suppressed = 0

    def allow(self) -> bool:
        now = time.monotonic()
        if now - self._last >= self.interval:
            self._last = now
            return True
        self.suppressed += 1
        return False


class CommandInputs:
    """The three command subscriptions of the node.

    ``now()`` gives the node clock (simulated time, monotonic across resets) used to stamp
    recordings; ``on_command(valid)`` is called after each command (watchdog, lockstep).
    """

    def __init__(
        self,
        node: Node,
        sim: Callable[[], Simulator],
        now: Callable[[], float],
        recorder: BagRecorder | None,
        on_command: Callable[[bool], None],
    ) -> None:
        self._node, self._sim, self._now, self._recorder, self._on_command = node, sim, now, recorder, on_command
        self.received = {topic.name: 0 for topic in t.INPUT_TOPICS}
        self.refused = 0
        self.last_refusal = ""
        self.lost = 0  # sequence-number gaps: messages a publisher sent that never arrived
        self.lost_dds = 0  # what the middleware's message_lost event reported
        self._last_sequence: dict[tuple[str, bytes], int] = {}
        self._throttles = {topic.name: _Throttle(WARN_INTERVAL_S) for topic in t.INPUT_TOPICS}
        self._lost_throttle = _Throttle(WARN_INTERVAL_S)
        qos = QoSProfile(depth=QUEUE_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
        self.subscriptions: dict[str, Any] = {}
        for topic in t.INPUT_TOPICS:
            events = SubscriptionEventCallbacks(message_lost=functools.partial(self._dds_lost, topic.name))
            self.subscriptions[topic.name] = node.create_subscription(Float64, topic.name, self._callback(topic.name),
                                                                      qos, event_callbacks=events)

    def _dds_lost(self, name: str, info: Any) -> None:
        self.lost_dds += int(info.total_count_change)
        self._warn_lost(name)

    def _warn_lost(self, name: str) -> None:
        if self._lost_throttle.allow():
            self._node.get_logger().warning(
                f"commands lost on {self._node.resolve_topic_name(name)}: {self.lost} by sequence gaps, "
                f"{self.lost_dds} reported by the middleware so far (a controller faster than the node takes them)")

    def _sequence(self, name: str, info: Any) -> None:
        """Count the gap since this publisher's previous message (publication sequence numbers)."""
        sequence = info.get("publication_sequence_number") if isinstance(info, dict) else None
        gid = info.get("publisher_gid") if isinstance(info, dict) else None
        if sequence is None or not gid:
            return
        key = (name, bytes(gid["data"]) if isinstance(gid, dict) else bytes(gid))
        previous = self._last_sequence.get(key)
        self._last_sequence[key] = sequence
        if previous is not None and sequence > previous + 1:
            self.lost += sequence - previous - 1
            self._warn_lost(name)

    def _callback(self, name: str) -> Callable[[Float64, Any], None]:
        def drain(msg: Float64, info: Any) -> None:
            self._handle(name, msg, info)
            self._take(name)  # the rest of the queue, without a wait per message

        return drain

    def _handle(self, name: str, msg: Float64, info: Any) -> None:
        self._sequence(name, info)
        self.receive(name, msg.data)

    def _take(self, name: str) -> int:
        subscription = self.subscriptions[name]
        for taken_so_far in range(DRAIN_LIMIT):
            with subscription.handle:
                taken = subscription.handle.take_message(Float64, False)
            if taken is None:
                return taken_so_far
            self._handle(name, *taken)
        return DRAIN_LIMIT

    def take_queued(self) -> int:
        """Every command already queued, on every topic, without the executor; returns how many.

        The node's loop calls this between batches: a take from an empty queue costs a few
        microseconds, an executor wait (which would run the same callbacks) about a millisecond.
        Taken in topic order, each topic's messages in their order of arrival, as the executor
        would run them.
        """
        return sum(self._take(name) for name in self.subscriptions)

    def receive(self, name: str, value: float) -> None:
        """One command on the input topic ``name`` (relative), from ROS or from a Foxglove client."""
        self.received[name] += 1
        if self._recorder is not None:
            self._recorder.write_command(name, self._now(), value)
        try:
            getattr(self._sim(), t.topic(name).setter)(value)
        except CommandError as err:
            self.refused += 1
            self.last_refusal = f"{self._node.resolve_topic_name(name)}: {err}"
            throttle = self._throttles[name]
            if throttle.allow():
                extra = f" ({throttle.suppressed} more suppressed)" if throttle.suppressed else ""
                throttle.suppressed = 0
                self._node.get_logger().warning(
                    f"refused command on {self._node.resolve_topic_name(name)}: value {value!r}: {err}; "
                    f"keeping the last valid command{extra}")
            self._on_command(False)
            return
        self._on_command(True)
