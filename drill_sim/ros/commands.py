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
"""

from __future__ import annotations

import time
from collections.abc import Callable

from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64

from drill_sim.errors import CommandError
from drill_sim.io import topics as t
from drill_sim.io.recorder import BagRecorder
from drill_sim.stepping.simulator import Simulator

WARN_INTERVAL_S = 2.0  # wall seconds between warnings per topic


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
        self._throttles = {topic.name: _Throttle(WARN_INTERVAL_S) for topic in t.INPUT_TOPICS}
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.subscriptions = [
            node.create_subscription(Float64, topic.name, self._callback(topic.name), qos) for topic in t.INPUT_TOPICS
        ]

    def _callback(self, name: str) -> Callable[[Float64], None]:
        return lambda msg: self.receive(name, msg.data)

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
