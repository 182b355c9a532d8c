"""``drill-sim replay`` (drill_sim.ros.player) republishes every recorded message with its timing.

Tolerance, by the middleware's receive stamps in a subscriber on a private ROS domain, each
message's arrival against its recorded offset (scaled by --rate), aligned on the median error:
99 % of the messages within 50 ms and none beyond 250 ms, and the arrivals' rate within 1 % of
the asked one. A percentile, not the worst case, carries the tight bound: on the 2-core CI
machine the player, its subscriber and the DDS threads share the cores, and one scheduler stall
of ~100 ms was seen once in CI (worst 103 ms) while every other message was on time. A player that
ignored --rate, drifted, or paced from the previous message instead of the schedule fails all three.
"""

from __future__ import annotations

import os
import random
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

from drill_sim.io.reader import read_bag

pytestmark = pytest.mark.ros
TYPICAL = 0.05  # s: the 99th percentile of the timing error
STALL = 0.25  # s: any one message, so that a single scheduler stall on a loaded machine passes
RATE_ERROR = 0.01  # relative error of the arrivals' rate against --rate


def _receiver(times: list[float]):
    """Callback keeping the middleware's receive time [s], not when Python got round to it."""

    def callback(msg, info) -> None:
        times.append(info["received_timestamp"] * 1e-9)

    return callback


@pytest.mark.slow
def test_replay_republishes_every_message_on_time(recorded, tmp_path) -> None:
    import rclpy
    from drill_sim_msgs.msg import DrillState, LateralState
    from geometry_msgs.msg import WrenchStamped
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64, String

    bag, _, _ = recorded
    series = {k: v for k, v in read_bag(bag).items() if len(v)}
    types = {"drill/state": DrillState, "lateral/state": LateralState, "bit/wrench": WrenchStamped,
             "drill_sim/config": String}
    domain = random.SystemRandom().randint(1, 200)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = Node("replay_test", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    got: dict[str, list[float]] = defaultdict(list)
    for name in series:
        latched = name == "drill_sim/config"
        qos = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
        node.create_subscription(types.get(name, Float64), "/" + name, _receiver(got[name]), qos)
    clocks: list[int] = []
    node.create_subscription(Clock, "/clock", lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec),
                             QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE))
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.pop("ROS_LOCALHOST_ONLY", None)
    rate = 2.0
    proc = subprocess.Popen([sys.executable, "-m", "drill_sim", "replay", str(bag), "--rate", str(rate),
                             "--wait-subscribers", "15", "--delay", "0.5", "--no-progress"], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT)
    expected = {name: len(s) for name, s in series.items()}
    try:
        deadline = time.monotonic() + 30
        while proc.poll() is None or any(len(got[n]) < k for n, k in expected.items()):
            ex.spin_once(timeout_sec=0.01)
            if time.monotonic() > deadline:
                break
        out = proc.communicate(timeout=10)[0].decode()
    finally:
        if proc.poll() is None:
            proc.kill()
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    assert proc.returncode == 0, out
    assert {n: len(got[n]) for n in expected} == expected, out
    first_log = min(int(s.time_ns[0]) for s in series.values())
    offsets, arrivals = [], []
    for name, s in series.items():
        if name == "drill_sim/config":
            continue  # latched, may arrive again on late joining; its offset is 0 anyway
        offsets.extend((s.time_ns - first_log) * 1e-9 / rate)
        arrivals.extend(got[name])
    offset, arrival = np.asarray(offsets), np.asarray(arrivals) - min(arrivals)
    error = arrival - offset
    error -= np.median(error)
    slope = np.polyfit(offset, arrival, 1)[0]
    typical, worst = np.quantile(np.abs(error), 0.99), np.max(np.abs(error))
    report = f"99th percentile {typical * 1e3:.1f} ms, worst {worst * 1e3:.1f} ms, rate ratio {slope:.4f}"
    assert typical < TYPICAL and worst < STALL, report
    assert abs(slope - 1.0) < RATE_ERROR, report
    assert clocks and clocks == sorted(clocks) and clocks[-1] == max(int(s.time_ns[-1]) for s in series.values())


def test_replay_topic_filter_and_errors(recorded, capsys) -> None:
    from drill_sim.cli.main import main

    bag, _, _ = recorded
    assert main(["replay", str(bag), "--topics", "/nope"]) == 2
    assert "topics not in recording" in capsys.readouterr().err
    assert main(["replay", str(Path(bag).parent / "missing")]) == 2
