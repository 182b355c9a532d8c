"""`drill-sim pub` and `drill-sim echo`: drive and watch a running sim_node without a ROS install.

The PyPI ROS 2 wheels have no ``ros2`` command line, so a second terminal needs something to
send a command with; with a ROS install, ``ros2 topic pub``/``echo`` do the same.
"""

from __future__ import annotations

import math
import os
import time

from drill_sim.errors import CommandError
from drill_sim.io import topics as t

DISCOVERY_S = 1.0  # time for the node and this process to discover each other before the first publish


def _qualified(name: str, namespace: str) -> str:
    """``top_drive/speed_cmd`` in ``/rig1`` is ``/rig1/top_drive/speed_cmd``."""
    return t.qualify(name.lstrip("/"), namespace)


def publish(topic: str, value: float, namespace: str = "/", repeat: int = 1, rate: float = 10.0) -> None:
    """Publish a ``std_msgs/Float64`` command ``repeat`` times at ``rate`` Hz."""
    if t.topic(topic).direction is not t.Direction.INPUT:
        raise CommandError(f"{topic}: not a command topic; use one of {[x.name for x in t.INPUT_TOPICS]}")
    if not math.isfinite(value):
        raise CommandError(f"{topic}: {value} is not finite")
    import rclpy
    from std_msgs.msg import Float64

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    rclpy.init()
    try:
        node = rclpy.create_node("drill_sim_pub")
        publisher = node.create_publisher(Float64, _qualified(topic, namespace), 10)
        time.sleep(DISCOVERY_S)
        for k in range(repeat):
            publisher.publish(Float64(data=float(value)))
            if k + 1 < repeat:
                time.sleep(1.0 / rate)
        time.sleep(0.2)  # let the last message leave before the participant goes
        node.destroy_node()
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
