"""``drill-sim replay``: republish a recording on ROS 2 with its original timing.

Messages are published as the recorded CDR bytes (no decode/encode), each at
``start + (log_time − first log time) / rate`` of the wall clock
(:class:`~drill_sim.playback.replay.Pacer`), with ``/clock`` carrying the log time before each
new time stamp (run consumers with ``use_sim_time:=true``). Each publisher offers the recorded
QoS (:class:`~drill_sim.playback.replay.RecordedTopic`). A topic whose message type has no
Python package installed (``import <pkg>.msg`` fails) is skipped with one line on stderr.
``delay`` seconds pass before the first message so subscribers can discover the publishers;
``wait_subscribers`` (seconds, 0: off) first waits until every topic has a subscriber.
"""

from __future__ import annotations

import importlib
import os
import sys
import time
from collections.abc import Callable, Iterable
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from drill_sim.io.errors import BagError
from drill_sim.playback.replay import Pacer, RecordedTopic, Recording, ReplayStats


def message_class(msgtype: str) -> Any:
    """``pkg/msg/Type`` -> the rosidl Python class, or ``None`` if the package is not installed."""
    pkg, _, name = msgtype.rpartition("/")
    try:
        return getattr(importlib.import_module(pkg.replace("/", ".")), name)
    except (ImportError, AttributeError):
        return None


def qos(topic: RecordedTopic) -> QoSProfile:
    """The QoS a replaying publisher offers: the recorded one."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=topic.depth,
        reliability=ReliabilityPolicy.RELIABLE if topic.reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if topic.latched else DurabilityPolicy.VOLATILE,
    )


def replay(
    path: str | os.PathLike[str], rate: float = 1.0, topics: Iterable[str] | None = None, clock: bool = True,
    delay: float = 1.0, linger: float = 0.5, warn: Callable[[str], None] | None = None,
    should_stop: Callable[[], bool] | None = None, progress: bool = False, wait_subscribers: float = 0.0,
) -> ReplayStats:
    """Republish the recording at ``path`` (optionally only ``topics``) at ``rate`` times real time."""
    pacer = Pacer(rate, should_stop)
    warn = warn or (lambda text: print(f"drill-sim replay: {text}", file=sys.stderr))
    with Recording(path) as recording:
        selected, classes, skipped = [], {}, []
        for topic in recording.topics(topics):
            cls = message_class(topic.msgtype)
            if cls is None:
                skipped.append(topic.name)
                warn(f"skipping {topic.name}: message type {topic.msgtype} is not installed")
                continue
            selected.append(topic)
            classes[topic.name] = cls
        if not selected:
            raise BagError(f"{recording.path}: no topic to replay (none selected, or none of an installed type)")

        context = Context()
        rclpy.init(context=context)
        node = Node("drill_sim_replay", context=context)
        try:
            pubs = {topic.name: node.create_publisher(classes[topic.name], topic.name, qos(topic)) for topic in selected}
            clock_pub = (node.create_publisher(Clock, "/clock", QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
                         if clock else None)
            total = sum(topic.count for topic in selected)
            bar = None
            if progress and total:
                from tqdm import tqdm

                bar = tqdm(total=total, unit="msg", desc="replay", leave=False)
            if wait_subscribers > 0:  # until every topic has a subscriber (or the time is up)
                deadline = time.monotonic() + wait_subscribers
                while time.monotonic() < deadline and not all(pub.get_subscription_count() > 0 for pub in pubs.values()):
                    time.sleep(0.05)
            time.sleep(max(0.0, delay))
            published = 0
            last_clock: int | None = None
            for name, timestamp, data in pacer.paced(recording.messages(selected)):
                if clock_pub is not None and timestamp != last_clock:
                    sec, nanosec = divmod(timestamp, 1_000_000_000)
                    msg = Clock()
                    msg.clock.sec, msg.clock.nanosec = sec, nanosec
                    clock_pub.publish(msg)
                    last_clock = timestamp
                pubs[name].publish(data)
                published += 1
                if bar is not None and published % 500 == 0:
                    bar.update(published - bar.n)
            if bar is not None:
                bar.close()
            elapsed = pacer.elapsed
            time.sleep(max(0.0, linger))  # let reliable writers deliver the tail before the node goes
            return ReplayStats(published, sorted(pubs), skipped, pacer.lateness_max, elapsed, pacer.stopped)
        finally:
            node.destroy_node()
            rclpy.shutdown(context=context)
