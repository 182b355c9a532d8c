"""Benchmark of the node: ``python -m drill_sim.ros.bench [--duration 60] [--fast-duration 20]``.

Three runs on the same rig (default: the installed ``config/default.yaml``):

1. ``realtime`` node for ``--duration`` wall seconds (not recorded): real-time factor, late
   steps per 10 000 (a step finished more than one publish period after real time reached
   it), step-time percentiles, lag at the end;
2. ``fast`` node recording to a temporary bag, for ``--fast-duration`` simulated seconds;
3. the Simulator alone (``advance`` per publish period plus ``outputs()``, no ROS, no bag).

The node runs in this process (same code path as ``sim_node``, same figures as its
``diagnostics``); nothing subscribes, so DDS cost is the publishers' alone. Figures only: the
machine's load decides them.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from drill_sim.ros import settings as st
from drill_sim.ros.sim_node import SimNode
from drill_sim.stepping.simulator import Simulator


def _node(mode: str, record: str, config: str, overrides: list[str]) -> SimNode:
    params = [Parameter("mode", value=mode), Parameter("record", value=record), Parameter("config", value=config)]
    if overrides:
        params.append(Parameter("set", value=overrides))
    return SimNode(parameter_overrides=params)


def _percentiles(node: SimNode) -> str:
    p50, p99, p999, pmax = node.step_times.percentiles((50, 99, 99.9, 100))
    return f"p50 {p50 * 1e3:.3f} ms, p99 {p99 * 1e3:.3f} ms, p99.9 {p999 * 1e3:.3f} ms, max {pmax * 1e3:.3f} ms"


def bench_realtime(duration: float, config: str, overrides: list[str]) -> None:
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
        lag = rt.lag(node.sim.state.steps, time.perf_counter()) if rt else float("nan")
        print(f"realtime  {wall:.1f} s wall, {node.now_s():.3f} s simulated: real-time factor {node.now_s() / wall:.3f}")
        print(f"          {steps} steps of {node.sim.dt * 1e3:g} ms, late {late} ({1e4 * late / max(steps, 1):.1f} per "
              f"10 000), lag at end {lag * 1e3:.1f} ms")
        print(f"          step time {_percentiles(node)}")
        print(f"          refactorisations {node.sim.state.refactorisations}, substeps {node.sim.state.substeps}")
    finally:
        executor.remove_node(node)
        node.close()
        node.destroy_node()


def bench_fast(sim_seconds: float, config: str, overrides: list[str]) -> float:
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
    rtf = sim_seconds / wall
    print(f"fast      {sim_seconds:g} s simulated in {wall:.2f} s with recording ({size / 1e6:.1f} MB bag): "
          f"real-time factor {rtf:.2f}")
    return rtf


def bench_headless(sim_seconds: float, config: str, overrides: list[str]) -> float:
    from drill_sim import config as cfg

    sim = Simulator(cfg.load(config or None, overrides))
    period = max(1, int(round(1.0 / (sim.config.output.rate * sim.dt)))) * sim.dt
    start = time.perf_counter()
    while sim.time < sim_seconds - 1e-9:
        sim.advance(period)
        sim.outputs()
    wall = time.perf_counter() - start
    rtf = sim_seconds / wall
    print(f"headless  {sim_seconds:g} s simulated in {wall:.2f} s (Simulator alone): real-time factor {rtf:.2f}")
    return rtf


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m drill_sim.ros.bench", description=__doc__.split("\n")[0])
    parser.add_argument("--duration", type=float, default=60.0, help="realtime run, wall seconds (default 60)")
    parser.add_argument("--fast-duration", type=float, default=20.0, help="fast/headless runs, simulated s (20)")
    parser.add_argument("--config", default="", help="rig YAML (default: config/default.yaml)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--skip-realtime", action="store_true")
    args = parser.parse_args(argv)
    config = args.config or str(st.default_config_path() or "")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    print(f"rig: {config or 'built-in defaults'} {' '.join(args.overrides)}")
    rclpy.init()
    try:
        if not args.skip_realtime:
            bench_realtime(args.duration, config, args.overrides)
        fast = bench_fast(args.fast_duration, config, args.overrides)
        headless = bench_headless(args.fast_duration, config, args.overrides)
        print(f"node overhead (fast with recording vs headless): {100 * (1 - fast / headless):.0f} % of the throughput")
    finally:
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
