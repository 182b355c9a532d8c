"""``drill-sim replay``: republish a recording on ROS 2 with its original timing.

Messages are published as the recorded CDR bytes (no decode/encode), each at
``start + (log_time − first log time) / rate`` of the wall clock, with ``/clock`` carrying the
log time before each new time stamp (run consumers with ``use_sim_time:=true``). The QoS of
each publisher is the recorded offered QoS (reliability, durability: the config topic and
``drill/state`` are transient-local, so a late subscriber still gets them), and at least the
QoS the node offers on a drill_sim topic (:mod:`drill_sim.io.topics`): a bag recorded before
``drill/state`` was recorded as transient-local still replays to our controllers, whose
transient-local subscription a volatile publisher could not match. A topic whose message type has no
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
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from drill_sim.io.errors import BagError
from drill_sim.io.reader import resolve_bag


@dataclass
class ReplayStats:
    published: int
    topics: list[str]
    skipped: list[str]
    lateness_max: float  # [s] worst wall-clock lateness of a publish vs its target
    duration: float  # [s] wall time of the replay (after the delay)
    stopped: bool


def message_class(msgtype: str) -> Any:
    """``pkg/msg/Type`` -> the rosidl Python class, or ``None`` if the package is not installed."""
    pkg, _, name = msgtype.rpartition("/")
    module_name = pkg.replace("/", ".")
    try:
        return getattr(importlib.import_module(module_name), name)
    except (ImportError, AttributeError):
        return None


def _qos(conn: Any) -> Any:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    profiles = getattr(getattr(conn, "ext", None), "offered_qos_profiles", None) or []
    reliable, latched, depth = True, False, 100
    if profiles:
        q = profiles[0]
        reliable = getattr(q.reliability, "name", "RELIABLE") != "BEST_EFFORT"
        latched = getattr(q.durability, "name", "") == "TRANSIENT_LOCAL"
        depth = max(int(getattr(q, "depth", 10) or 10), 10) if latched else 100
    from drill_sim.io.topics import ALL_TOPICS

    name = conn.topic.strip("/")
    for topic in ALL_TOPICS:
        if topic.latched and not latched and (name == topic.name or name.endswith("/" + topic.name)):
            latched, depth = True, max(10, topic.depth)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def replay(
    path: str | os.PathLike[str], rate: float = 1.0, topics: Iterable[str] | None = None, clock: bool = True,
    delay: float = 1.0, linger: float = 0.5, warn: Callable[[str], None] | None = None,
    should_stop: Callable[[], bool] | None = None, progress: bool = False, wait_subscribers: float = 0.0,
) -> ReplayStats:
    if not rate > 0:  # noqa: SIM201
        raise BagError(f"--rate {rate}: must be positive")
    warn = warn or (lambda text: print(f"drill-sim replay: {text}", file=sys.stderr))
    p = resolve_bag(path)
    from rosbags.highlevel import AnyReader

    try:
        reader = AnyReader([p])
        reader.open()
    except Exception as exc:  # noqa: BLE001 - any failure to open is one line
        text = " ".join(str(exc).split()) or type(exc).__name__
        raise BagError(f"{p}: cannot open recording ({text}); if it was cut short try `drill-sim bag recover {p}`") from None
    try:
        return _replay_open(reader, p, rate, topics, clock, delay, linger, warn, should_stop, progress,
                            wait_subscribers)
    finally:
        reader.close()


def _replay_open(reader: Any, p: Path, rate: float, topics: Iterable[str] | None, clock: bool, delay: float,
                 linger: float, warn: Callable[[str], None], should_stop: Callable[[], bool] | None,
                 progress: bool, wait_subscribers: float = 0.0) -> ReplayStats:
    wanted = None if topics is None else {name.strip("/") for name in topics}
    if not reader.connections:
        raise BagError(f"{p}: recording holds no topics")
    present = {c.topic.strip("/") for c in reader.connections}
    if wanted is not None and wanted - present:
        raise BagError(f"{p}: topics not in recording: {', '.join(sorted(wanted - present))}")
    conns, classes, skipped = [], {}, []
    for conn in reader.connections:
        if wanted is not None and conn.topic.strip("/") not in wanted:
            continue
        cls = message_class(conn.msgtype)
        if cls is None:
            skipped.append(conn.topic)
            warn(f"skipping {conn.topic}: message type {conn.msgtype} is not installed")
            continue
        conns.append(conn)
        classes[conn.id] = cls
    if not conns:
        raise BagError(f"{p}: no topic to replay (none selected, or none of an installed type)")

    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    context = Context()
    rclpy.init(context=context)
    node = Node("drill_sim_replay", context=context)
    try:
        pubs = {}
        by_topic: dict[str, Any] = {}
        for conn in conns:
            if conn.topic not in by_topic:
                by_topic[conn.topic] = node.create_publisher(classes[conn.id], conn.topic, _qos(conn))
            pubs[conn.id] = by_topic[conn.topic]
        clock_pub = node.create_publisher(Clock, "/clock", QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)) if clock else None
        total = sum(int(getattr(c, "msgcount", 0) or 0) for c in conns)
        bar = None
        if progress and total:
            from tqdm import tqdm

            bar = tqdm(total=total, unit="msg", desc="replay", leave=False)
        if wait_subscribers > 0:  # until every topic has a subscriber (or the time is up)
            deadline = time.monotonic() + wait_subscribers
            while time.monotonic() < deadline and not all(pub.get_subscription_count() > 0 for pub in by_topic.values()):
                time.sleep(0.05)
        time.sleep(max(0.0, delay))
        start = time.monotonic()
        first_ns: int | None = None
        last_clock: int | None = None
        published, late, stopped = 0, 0.0, False
        messages = reader.messages(connections=conns)
        while True:
            try:
                conn, timestamp, data = next(messages)
            except StopIteration:
                break
            except Exception as exc:  # noqa: BLE001 - a cut file ends the replay with one line
                text = " ".join(str(exc).split()) or type(exc).__name__
                raise BagError(f"{p}: truncated or corrupt recording after {published} messages ({text})") from None
            if first_ns is None:
                first_ns = timestamp
            target = start + (timestamp - first_ns) * 1e-9 / rate
            while True:
                now = time.monotonic()
                if now >= target:
                    break
                time.sleep(min(target - now, 0.05))
                if should_stop is not None and should_stop():
                    break
            if should_stop is not None and should_stop():
                stopped = True
                break
            late = max(late, time.monotonic() - target)
            if clock_pub is not None and timestamp != last_clock:
                sec, nsec = divmod(int(timestamp), 1_000_000_000)
                msg = Clock()
                msg.clock.sec, msg.clock.nanosec = sec, nsec
                clock_pub.publish(msg)
                last_clock = timestamp
            pubs[conn.id].publish(bytes(data))
            published += 1
            if bar is not None and published % 500 == 0:
                bar.update(published - bar.n)
        if bar is not None:
            bar.close()
        elapsed = time.monotonic() - start
        time.sleep(max(0.0, linger))  # let reliable writers deliver the tail before the node goes
        return ReplayStats(published, sorted(by_topic), skipped, late, elapsed, stopped)
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
