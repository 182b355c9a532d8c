"""Node figures of ``drill-sim bench --node`` (three runs on the same rig) and ``--live``.


1. ``realtime`` node for ``--duration`` wall seconds (not recorded): real-time factor, late
   steps per 10 000 (a step finished more than one publish period after real time reached
   it), step-time percentiles, lag at the end;
2. ``fast`` node recording to a temporary bag, for ``--fast-duration`` simulated seconds;
3. the Simulator alone (``advance`` per publish period plus ``outputs()``, no ROS, no bag).

The node runs in this process (same code path as ``sim_node``, same figures as its
``diagnostics``); nothing subscribes, so DDS cost is the publishers' alone. Figures only: the
machine's load decides them.

``--live`` (:func:`bench_live`): what the live Foxglove server costs with nobody connected, in
``fast`` mode (not recording) and in a headless run (``drill-sim run``'s loop, not recording):
each without and with the server, alternating, ``repeats`` times; the best wall time of each
is compared (the least disturbed run on a shared machine).
"""

from __future__ import annotations

import os
import socket
import tempfile
import time
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from drill_sim.ros import settings as st
from drill_sim.ros.sim_node import SimNode
from drill_sim.stepping.simulator import Simulator


def _node(mode: str, record: str, config: str, overrides: list[str], foxglove_port: int = 0) -> SimNode:
    params = [Parameter("mode", value=mode), Parameter("record", value=record), Parameter("config", value=config),
              Parameter("foxglove_port", value=foxglove_port)]
    if overrides:
        params.append(Parameter("set", value=overrides))
    return SimNode(parameter_overrides=params)


def _percentiles(node: SimNode) -> str:
    p50, p99, p999, pmax = node.step_times.percentiles((50, 99, 99.9, 100))
    return f"p50 {p50 * 1e3:.3f} ms, p99 {p99 * 1e3:.3f} ms, p99.9 {p999 * 1e3:.3f} ms, max {pmax * 1e3:.3f} ms"


def bench_realtime(duration: float, config: str, overrides: list[str]) -> dict:
    """``realtime`` node for ``duration`` wall seconds, not recorded."""
    node = _node("realtime", "none", config, overrides)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    start = time.perf_counter()
    try:
        while time.perf_counter() - start < duration:
            executor.spin_once(timeout_sec=0.05)
        wall = time.perf_counter() - start
        rt = node.realtime
        steps = node.step_times.total_steps
        late = rt.late_steps if rt else 0
        p50, p99, p999, pmax = node.step_times.percentiles((50, 99, 99.9, 100))
        return {
            "wall_s": wall,
            "simulated_s": node.now_s(),
            "real_time_factor": node.now_s() / wall,
            "steps": steps,
            "late_steps": late,
            "late_per_10000": 1e4 * late / max(steps, 1),
            "lag_at_end_ms": 1e3 * (rt.lag(node.sim.state.steps, time.perf_counter()) if rt else float("nan")),
            "batch_time_ms": {"p50": p50 * 1e3, "p99": p99 * 1e3, "p99.9": p999 * 1e3, "max": pmax * 1e3},
        }
    finally:
        executor.remove_node(node)
        node.close()
        node.destroy_node()


def bench_fast(sim_seconds: float, config: str, overrides: list[str]) -> dict:
    """``fast`` node recording to a temporary bag for ``sim_seconds`` simulated seconds."""
    with tempfile.TemporaryDirectory() as tmp:
        node = _node("fast", str(Path(tmp) / "bench.mcap"), config, overrides)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        start = time.perf_counter()
        try:
            while node.now_s() < sim_seconds - 1e-9:
                node.advance_period()
                executor.spin_once(timeout_sec=0)
            wall = time.perf_counter() - start
        finally:
            executor.remove_node(node)
            node.close()
            node.destroy_node()
        size = sum(f.stat().st_size for f in Path(tmp).rglob("*") if f.is_file())
    return {"simulated_s": sim_seconds, "wall_s": wall, "real_time_factor": sim_seconds / wall, "bag_mb": size / 1e6}


def bench_headless(sim_seconds: float, config: str, overrides: list[str]) -> dict:
    """The Simulator alone, stepped per publish period with ``outputs()``: no ROS, no bag."""
    from drill_sim import config as cfg

    sim = Simulator(cfg.load(config or None, overrides))
    period = max(1, int(round(1.0 / (sim.config.output.rate * sim.dt)))) * sim.dt
    start = time.perf_counter()
    while sim.time < sim_seconds - 1e-9:
        sim.advance(period)
        sim.outputs()
    wall = time.perf_counter() - start
    return {"simulated_s": sim_seconds, "wall_s": wall, "real_time_factor": sim_seconds / wall}


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _fast_wall(sim_seconds: float, config: str, foxglove_port: int) -> float:
    """Wall time of a ``fast`` node (not recording) over ``sim_seconds``, optionally serving Foxglove."""
    node = _node("fast", "none", config, [], foxglove_port)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        start = time.perf_counter()
        while node.now_s() < sim_seconds - 1e-9:
            node.advance_period()
            executor.spin_once(timeout_sec=0)
        return time.perf_counter() - start
    finally:
        executor.remove_node(node)
        node.close()
        node.destroy_node()


def _headless_wall(sim_seconds: float, config: str, live: bool) -> float:
    """Wall time of ``run_headless`` (no recording) over ``sim_seconds``, optionally serving Foxglove."""
    from drill_sim import config as cfg
    from drill_sim.io.live import HeadlessLive
    from drill_sim.stepping.run import run_headless

    sim = Simulator(cfg.load(config or None))
    server = HeadlessLive(sim, _free_port()) if live else None
    return run_headless(sim, sim_seconds, progress=False, live=server).wall_time


def bench_live(sim_seconds: float, config: str | None, repeats: int = 3) -> dict:
    """The live server's cost with nobody connected: fast node and headless run, without/with it."""
    config = config or str(st.default_config_path() or "")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    walls: dict[str, list[float]] = {"fast": [], "fast_live": [], "headless": [], "headless_live": []}
    rclpy.init()
    try:
        for _ in range(repeats):  # alternating, so a load change on the machine hits both alike
            walls["fast"].append(_fast_wall(sim_seconds, config, 0))
            walls["fast_live"].append(_fast_wall(sim_seconds, config, _free_port()))
            walls["headless"].append(_headless_wall(sim_seconds, config, False))
            walls["headless_live"].append(_headless_wall(sim_seconds, config, True))
    finally:
        rclpy.try_shutdown()
    best = {key: min(values) for key, values in walls.items()}
    return {
        "simulated_s": sim_seconds, "repeats": repeats, "walls_s": walls,
        "fast_rtf": sim_seconds / best["fast"], "fast_live_rtf": sim_seconds / best["fast_live"],
        "headless_rtf": sim_seconds / best["headless"], "headless_live_rtf": sim_seconds / best["headless_live"],
        "fast_live_cost": best["fast_live"] / best["fast"] - 1.0,
        "headless_live_cost": best["headless_live"] / best["headless"] - 1.0,
    }


def report_live(figures: dict) -> list[str]:
    f = figures
    return [
        f"live server     nobody connected, best of {f['repeats']} alternating runs of {f['simulated_s']:g} s:",
        f"                fast node RTF {f['fast_rtf']:.2f} without, {f['fast_live_rtf']:.2f} with "
        f"({100 * f['fast_live_cost']:+.1f} % wall time)",
        f"                headless run RTF {f['headless_rtf']:.2f} without, {f['headless_live_rtf']:.2f} with "
        f"({100 * f['headless_live_cost']:+.1f} % wall time)",
    ]


def run(realtime_seconds: float, fast_seconds: float, config: str | None) -> dict:
    """All three, in one ROS context; ``realtime_seconds`` 0 skips the realtime run."""
    config = config or str(st.default_config_path() or "")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    rclpy.init()
    try:
        figures = {"realtime": bench_realtime(realtime_seconds, config, []) if realtime_seconds > 0 else None}
        figures["fast_recording"] = bench_fast(fast_seconds, config, [])
        figures["headless"] = bench_headless(fast_seconds, config, [])
    finally:
        rclpy.try_shutdown()
    figures["fast_over_headless"] = (figures["fast_recording"]["real_time_factor"]
                                     / figures["headless"]["real_time_factor"])
    return figures


def report(figures: dict) -> list[str]:
    lines = []
    rt = figures["realtime"]
    if rt is not None:
        b = rt["batch_time_ms"]
        lines += [
            f"realtime node   {rt['wall_s']:.0f} s wall: RTF {rt['real_time_factor']:.3f}, late steps "
            f"{rt['late_steps']} of {rt['steps']} ({rt['late_per_10000']:.1f} per 10 000), lag at end "
            f"{rt['lag_at_end_ms']:.1f} ms",
            f"                batch time p50 {b['p50']:.2f} ms, p99 {b['p99']:.2f} ms, p99.9 {b['p99.9']:.2f} ms, "
            f"max {b['max']:.1f} ms",
        ]
    f, h = figures["fast_recording"], figures["headless"]
    lines += [
        f"fast node       recording: RTF {f['real_time_factor']:.2f} ({f['bag_mb']:.1f} MB bag for "
        f"{f['simulated_s']:g} s)",
        f"headless        same rig, per publish period: RTF {h['real_time_factor']:.2f}",
        f"fast/headless   {100 * figures['fast_over_headless']:.0f} %",
    ]
    return lines
