"""`drill-sim pub` and `drill-sim echo`: drive and watch a running sim_node without a ROS install.

The PyPI ROS 2 wheels have no ``ros2`` command line, so a second terminal needs something to
send a command with; with a ROS install, ``ros2 topic pub``/``echo`` do the same.

``pub`` waits (up to ``wait`` seconds) until a subscriber has matched, as ``ros2 topic pub
--once`` does, instead of sleeping a fixed time and publishing into the void, and waits for the
subscribers to acknowledge each message (reliable QoS) before it goes. Nobody listening is a
:class:`~drill_sim.errors.CommandError` (one line, exit 2), not a silent exit 0.
"""

from __future__ import annotations

import math
import os
import time

from drill_sim.errors import CommandError
from drill_sim.io import topics as t

MATCH_WAIT_S = 10.0  # longest wait for a subscriber to match (discovery on a loaded machine)
ACK_WAIT_S = 5.0  # longest wait for the subscribers to acknowledge a message


def _qualified(name: str, namespace: str) -> str:
    """``top_drive/speed_cmd`` in ``/rig1`` is ``/rig1/top_drive/speed_cmd``."""
    return t.qualify(name.lstrip("/"), namespace)


def publish(topic: str, value: float, namespace: str = "/", repeat: int = 1, rate: float = 10.0,
            wait: float = MATCH_WAIT_S) -> int:
    """Publish a ``std_msgs/Float64`` command ``repeat`` times at ``rate`` Hz; returns the subscriber count."""
    if t.topic(topic).direction is not t.Direction.INPUT:
        raise CommandError(f"{topic}: not a command topic; use one of {[x.name for x in t.INPUT_TOPICS]}")
    if not math.isfinite(value):
        raise CommandError(f"{topic}: {value} is not finite")
    import rclpy
    from rclpy.duration import Duration
    from std_msgs.msg import Float64

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    rclpy.init()
    try:
        node = rclpy.create_node("drill_sim_pub")
        name = _qualified(topic, namespace)
        publisher = node.create_publisher(Float64, name, 10)
        deadline = time.monotonic() + wait
        while publisher.get_subscription_count() == 0:
            if time.monotonic() > deadline:
                node.destroy_node()
                raise CommandError(f"{name}: no subscriber matched within {wait:g} s; nothing sent (is sim_node "
                                   f"running, in namespace {namespace}, on this ROS_DOMAIN_ID?)")
            time.sleep(0.05)
        time.sleep(0.2)  # the match is seen here first: give the subscriber's side a moment to match too
        for k in range(repeat):
            publisher.publish(Float64(data=float(value)))
            if k + 1 < repeat:
                time.sleep(1.0 / rate)
        if not publisher.wait_for_all_acked(Duration(seconds=ACK_WAIT_S)):
            node.destroy_node()
            raise CommandError(f"{name}: sent, but not acknowledged by its subscriber within {ACK_WAIT_S:g} s")
        matched = publisher.get_subscription_count()
        node.destroy_node()
        return matched
    finally:
        rclpy.try_shutdown()


def echo(topic: str, namespace: str = "/", count: int = 0) -> None:
    """Print a ``std_msgs/Float64`` output topic (or ``drill/state`` as one line per sample)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    known = t.topic(topic)
    if known.msgtype == t.FLOAT64:
        from std_msgs.msg import Float64 as message_type

        def line(msg) -> str:
            return f"{msg.data:.6g}"
    elif known.msgtype == t.DRILL_STATE:
        from drill_sim_msgs.msg import DrillState as message_type

        def line(msg) -> str:
            stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            return (f"t {stamp:9.3f} s  bit {msg.bit_rpm:7.1f} rpm  WOB {msg.wob / 1e3:7.1f} kN  "
                    f"TOB {msg.tob / 1e3:6.2f} kN·m  surface {msg.surface_torque / 1e3:6.2f} kN·m  "
                    f"{'STUCK' if msg.stuck else ''}")
    else:
        raise CommandError(f"{topic}: echo shows Float64 topics and drill/state, not {known.msgtype}")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    rclpy.init()
    seen = 0
    try:
        node = rclpy.create_node("drill_sim_echo")

        def show(msg) -> None:
            nonlocal seen
            seen += 1
            print(line(msg), flush=True)

        node.create_subscription(message_type, _qualified(topic, namespace), show, 10)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while rclpy.ok() and (count == 0 or seen < count):
            executor.spin_once(timeout_sec=0.1)
    except KeyboardInterrupt:
        pass
    finally:
        rclpy.try_shutdown()
