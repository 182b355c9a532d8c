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
the time spent in the server's per-sample hook, and pairs of whole runs without and with the
server, alternating, ``repeats`` times (median and range of the paired ratios).
"""

from __future__ import annotations

import os
import socket
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from drill_sim.outputs import Outputs
from drill_sim.ros import settings as st
from drill_sim.ros.sim_node import SimNode
from drill_sim.stepping.simulator import Simulator


def _node(mode: str, record: str, config: str, overrides: list[str], foxglove_port: int = 0) -> SimNode:
    params: list[Parameter[Any]] = [Parameter("mode", value=mode), Parameter("record", value=record),
                                    Parameter("config", value=config), Parameter("foxglove_port", value=foxglove_port)]
    if overrides:
        params.append(Parameter("set", value=overrides))
    return SimNode(parameter_overrides=params)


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


def _timed(run: Callable[[], object]) -> tuple[float, float]:
    """(wall, CPU) seconds of ``run()``; CPU time is the whole process's, the SDK's threads included."""
    wall, cpu = time.perf_counter(), time.process_time()
    run()
    return time.perf_counter() - wall, time.process_time() - cpu


def _fast_times(sim_seconds: float, config: str, foxglove_port: int) -> tuple[float, float, float, int]:
    """(wall, CPU, hook wall, samples) of a ``fast`` node (not recording) over ``sim_seconds``.

    With ``foxglove_port``, the node serves Foxglove and the hook's time (``live.publish``, the
    only per-sample call the server adds to the node's loop) is summed separately.
    """
    node = _node("fast", "none", config, [], foxglove_port)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    hook = [0.0]
    if node.live is not None:
        publish = node.live.publish

        def timed_publish(out: Outputs) -> None:
            start = time.perf_counter()
            publish(out)
            hook[0] += time.perf_counter() - start

        node.live.publish = timed_publish  # type: ignore[method-assign]

    def run() -> None:
        while node.now_s() < sim_seconds - 1e-9:
            node.advance_period()
            executor.spin_once(timeout_sec=0)

    try:
        return (*_timed(run), hook[0], node.published)
    finally:
        executor.remove_node(node)
        node.close()
        node.destroy_node()


def _headless_times(sim_seconds: float, config: str, live: bool) -> tuple[float, float, float, int]:
    """(wall, CPU, hook wall, samples) of ``run_headless`` (no recording) over ``sim_seconds``, optionally serving.

    With ``live``, the run's sink is a :class:`~drill_sim.io.live.LiveSink` with nothing inside
    it, so the hook's time (its ``write``, called once per sample) is all the server adds.
    """
    from drill_sim import config as cfg
    from drill_sim.io.live import LiveSink
    from drill_sim.stepping.run import RunResult, run_headless

    sim = Simulator(cfg.load(config or None))
    sink = LiveSink(sim, _free_port()) if live else None
    hook = [0.0]
    if sink is not None:
        write = sink.write

        def timed_write(outputs: Outputs) -> None:
            start = time.perf_counter()
            write(outputs)
            hook[0] += time.perf_counter() - start

        sink.write = timed_write  # type: ignore[method-assign]
    result: list[RunResult] = []
    wall, cpu = _timed(lambda: result.append(run_headless(sim, sim_seconds, sink=sink, progress=False)))
    return wall, cpu, hook[0], len(result[0].samples)


def bench_live(sim_seconds: float, config: str | None, repeats: int = 5) -> dict[str, Any]:
    """The live server's cost with nobody connected: fast node and headless run, without/with it.

    Two measures: the time spent in the server's per-sample hook as a share of the run (what
    the server adds to the loop, whatever the machine's load), and the ratio of whole runs'
    wall and CPU time with and without the server, run in alternating pairs (also catches any
    cost outside the hook, but on a loaded machine only as good as its scatter).
    """
    config = config or str(st.default_config_path() or "")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    times: dict[str, list[tuple[float, float, float, int]]] = {"fast": [], "fast_live": [], "headless": [],
                                                               "headless_live": []}
    rclpy.init()
    try:
        for i in range(repeats):  # alternating (and swapping the order), so load changes hit both alike
            fast = [("fast", 0), ("fast_live", _free_port())]
            headless = [("headless", False), ("headless_live", True)]
            for key, port in fast if i % 2 == 0 else fast[::-1]:
                times[key].append(_fast_times(sim_seconds, config, port))
            for key, live in headless if i % 2 == 0 else headless[::-1]:
                times[key].append(_headless_times(sim_seconds, config, live))
    finally:
        rclpy.try_shutdown()
    figures: dict[str, Any] = {"simulated_s": sim_seconds, "repeats": repeats, "times_s": times}
    for case in ("fast", "headless"):
        pairs = list(zip(times[case], times[f"{case}_live"], strict=True))  # run i without, run i with
        wall = [live[0] / bare[0] for bare, live in pairs]
        cpu = [live[1] / bare[1] for bare, live in pairs]
        figures[case] = {
            "rtf": sim_seconds / statistics.median(x[0] for x in times[case]),
            "rtf_live": sim_seconds / statistics.median(x[0] for x in times[f"{case}_live"]),
            "wall_ratio": statistics.median(wall), "wall_ratio_range": (min(wall), max(wall)),
            "cpu_ratio": statistics.median(cpu), "cpu_ratio_range": (min(cpu), max(cpu)),
            "hook_share": max(live[2] / live[0] for _, live in pairs),  # the worst run
            "hook_us_per_sample": 1e6 * statistics.median(live[2] / live[3] for _, live in pairs),
        }
    return figures


def report_live(figures: dict[str, Any]) -> list[str]:
    lines = [(f"live server     nobody connected; {figures['repeats']} pairs of runs of {figures['simulated_s']:g} s, "
              "without and with it, alternating:")]
    for case, label in (("fast", "fast node"), ("headless", "headless run")):
        f = figures[case]
        (w0, w1), (c0, c1) = f["wall_ratio_range"], f["cpu_ratio_range"]
        lines += [
            f"                {label:<12} server hook {f['hook_us_per_sample']:.1f} µs/sample, "
            f"{100 * f['hook_share']:.3f} % of the run's wall time (worst run)",
            f"                             median RTF {f['rtf']:.2f} without, {f['rtf_live']:.2f} with; with/without "
            f"wall {f['wall_ratio']:.3f} ({w0:.2f}-{w1:.2f}), CPU {f['cpu_ratio']:.3f} ({c0:.2f}-{c1:.2f})",
        ]
    return lines


def run(realtime_seconds: float, fast_seconds: float, config: str | None) -> dict[str, Any]:
    """All three, in one ROS context; ``realtime_seconds`` 0 skips the realtime run."""
    config = config or str(st.default_config_path() or "")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    rclpy.init()
    try:
        figures: dict[str, Any] = {"realtime": bench_realtime(realtime_seconds, config, []) if realtime_seconds > 0 else None}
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
