"""Node figures of ``drill-sim bench --node`` (three runs on the same rig) and ``--live``.


1. ``realtime`` node for ``--realtime-seconds`` wall seconds (not recorded) beside
   ``drill-sim echo drill/state`` and a 100 Hz ``stiff_pi`` controller node (child
   processes): real-time factor, late steps per 10 000 (a step finished more than one publish
   period after its own wall deadline), lag percentiles, the catch-up time after one injected
   stall, step-time percentiles (:func:`bench_realtime`);
2. ``fast`` node recording to a temporary bag, for ``--fast-duration`` simulated seconds;
3. the Simulator alone (``advance`` per publish period plus ``outputs()``, no ROS, no bag);
   2 and 3 run :data:`FAST_REPEATS` times in turn and the fastest of each is kept, as the
   recording figure of ``drill-sim bench`` is.

The node runs in this process (same loop as ``sim_node``, same figures as its
``diagnostics``), in a private ROS domain. Figures only: the machine's load decides them.

``--live`` (:func:`bench_live`): what the live Foxglove server costs with nobody connected, in
``fast`` mode (not recording) and in a headless run (``drill-sim run``'s loop, not recording):
the time spent in the server's per-sample hook, and pairs of whole runs without and with the
server, alternating, ``repeats`` times (median and range of the paired ratios).
"""

from __future__ import annotations

import math
import os
import random
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from drill_sim.errors import DrillSimError
from drill_sim.io import topics as t
from drill_sim.outputs import Outputs
from drill_sim.ros import settings as st
from drill_sim.ros import sim_node
from drill_sim.ros.cil import ros_env
from drill_sim.ros.sim_node import SimNode
from drill_sim.shutdown import sigterm_as_interrupt
from drill_sim.stepping.simulator import Simulator


def _node(mode: str, record: str, config: str, overrides: list[str], foxglove_port: int = 0,
          realtime_priority: int = 0) -> SimNode:
    params: list[Parameter[Any]] = [Parameter("mode", value=mode), Parameter("record", value=record),
                                    Parameter("config", value=config), Parameter("foxglove_port", value=foxglove_port),
                                    Parameter("realtime_priority", value=realtime_priority)]
    if overrides:
        params.append(Parameter("set", value=overrides))
    return SimNode(parameter_overrides=params)


STALL_S = 0.5  # the one stall injected into the realtime run [s of wall time]
FAST_REPEATS = 3  # fast-node and headless runs, in turn; the fastest of each is the figure
COMPANION_START_S = 60.0  # longest wait for the echo and the controller to connect (start-up on a loaded machine)


class _Companions:
    """``drill-sim echo drill/state`` and a 100 Hz ``stiff_pi`` controller node, as child processes.

    Their output goes to files in ``directory`` (the echo's: one line per state it printed).
    :meth:`stop` ends both (SIGINT, then SIGKILL after 5 s); it is safe to call at any point.
    """

    def __init__(self, directory: Path, domain: int, config: str) -> None:
        env = ros_env(domain)
        self.directory = directory
        self.echo_out = directory / "echo.out"
        controller = [sys.executable, "-m", "drill_sim.ros.controller_node", "--ros-args",  # = the stiff_pi entry point
                      "-p", "controller:=stiff_pi", "-p", "trigger:=timer", "-p", "rate:=100.0",
                      "-p", "speed_setpoint:=9.0"] + (["-p", f"config:={config}"] if config else [])
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self._files: list[Any] = []
        try:
            self._start("echo", [sys.executable, "-m", "drill_sim", "echo", "drill/state"], env, self.echo_out)
            self._start("stiff_pi", controller, env, directory / "stiff_pi.out")
        except BaseException:
            self.stop()
            raise

    def _start(self, name: str, args: list[str], env: dict[str, str], out: Path) -> None:
        stdout = open(out, "wb")  # noqa: SIM115 - closed in stop()
        self._files.append(stdout)
        err = open(self.directory / f"{name}.err", "wb")  # noqa: SIM115 - closed in stop()
        self._files.append(err)
        self.procs[name] = subprocess.Popen(args, stdout=stdout, stderr=err, env=env, stdin=subprocess.DEVNULL)

    def check_alive(self) -> None:
        for name, proc in self.procs.items():
            if proc.poll() is not None:
                raise DrillSimError(f"bench --node: {name} exited with code {proc.returncode}: {self.tail(name)}")

    def tail(self, name: str) -> str:
        text = (self.directory / f"{name}.err").read_text(errors="replace").strip().splitlines()
        return text[-1] if text else "(no output)"

    def echo_lines(self) -> int:
        with open(self.echo_out, "rb") as out:
            return sum(1 for _ in out)

    def stop(self) -> dict[str, int | None]:
        """End both; returns each one's exit code (None: had to be killed)."""
        codes: dict[str, int | None] = {}
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        for name, proc in self.procs.items():
            try:
                codes[name] = proc.wait(5.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
                codes[name] = None
        for f in self._files:
            f.close()
        self._files.clear()
        return codes


def _wait_for_companions(node: SimNode, executor: SingleThreadedExecutor, companions: _Companions) -> None:
    """Until the echo and the controller subscribe to drill/state and the controller's commands arrive."""
    deadline = time.monotonic() + COMPANION_START_S
    torque = t.TOP_DRIVE_TORQUE_CMD.name
    while node._state_pub.get_subscription_count() < 2 or node.inputs.received[torque] == 0:
        companions.check_alive()
        if time.monotonic() > deadline:
            raise DrillSimError(f"bench --node: the echo and the stiff_pi controller did not connect within "
                                f"{COMPANION_START_S:g} s ({node._state_pub.get_subscription_count()} subscriber(s) "
                                f"to drill/state, {node.inputs.received[torque]} torque commands)")
        executor.spin_once(timeout_sec=0.1)


def _percentiles_ms(values: list[float], qs: tuple[float, ...] = (50, 99, 100)) -> dict[str, float]:
    names = {50: "p50", 99: "p99", 99.9: "p99.9", 100: "max"}
    if not values:
        return {names[q]: math.nan for q in qs}
    return {names[q]: 1e3 * float(v) for q, v in zip(qs, np.percentile(values, qs), strict=True)}


def bench_realtime(duration: float, config: str, overrides: list[str], domain: int,
                   realtime_priority: int = 0) -> dict[str, Any]:
    """``realtime`` node for ``duration`` wall seconds beside ``drill-sim echo drill/state`` and ``stiff_pi``.

    The node runs in this process through :func:`~drill_sim.ros.sim_node.spin`, the loop of
    ``sim_node``; the echo and a 100 Hz stiff-pipe controller node (timer trigger, setpoint
    9 rad/s, commanding torque) run as child processes in the private ROS domain ``domain``.
    The realtime clock starts once both are connected. At a third of the run one callback
    blocks the loop for :data:`STALL_S`; the catch-up time is from its end to the first
    sample published less than one publish period behind real time. Late steps and lag
    percentiles are given outside that window (from the stall to the catch-up) and for the
    whole run; the lag is sampled at every published sample (its wall time minus the deadline
    of its step).
    """
    load_start = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        companions = _Companions(Path(tmp), domain, config)
        node: SimNode | None = None
        executor = SingleThreadedExecutor()
        try:
            node = _node("realtime", "none", config, overrides, realtime_priority=realtime_priority)
            executor.add_node(node)
            _wait_for_companions(node, executor, companions)
            executor.remove_node(node)  # spin() adds it again
            figures = _paced_run(node, executor, duration)
            companions.check_alive()
            figures["echo_states_printed"] = companions.echo_lines()
        finally:
            codes = companions.stop()
            if node is not None:
                if node in executor.get_nodes():
                    executor.remove_node(node)
                node.close()
                node.destroy_node()
    figures["companion_exit_codes"] = codes
    figures["realtime_priority"] = realtime_priority
    figures["load_average_1min"] = {"start": load_start[0], "end": os.getloadavg()[0]}
    return figures


def _paced_run(node: SimNode, executor: SingleThreadedExecutor, duration: float) -> dict[str, Any]:
    samples: list[tuple[float, float]] = []  # (wall time, lag) at each published sample
    stall: dict[str, float] = {}
    sample_done = node._sample_done

    scheduler: list[int] = []  # the loop's scheduling policy, seen at its first sample

    def sampled(period: float) -> None:
        if not scheduler and hasattr(os, "sched_getscheduler"):
            scheduler.append(os.sched_getscheduler(0))
        sample_done(period)
        if node.realtime is not None:
            now = time.perf_counter()
            lag = now - node.realtime.deadline(node.sim.state.steps)
            samples.append((now, lag))
            if "end" in stall and "caught_up" not in stall and lag < node.publish_period:
                stall["caught_up"], stall["late_caught_up"] = now, node.realtime.late_steps

    def block() -> None:  # a callback that blocks the loop
        timer.cancel()
        stall["start"], stall["late_start"] = time.perf_counter(), node.realtime.late_steps if node.realtime else 0
        time.sleep(STALL_S)
        stall["end"] = time.perf_counter()

    physics = [0.0]  # CPU seconds of this thread inside the batches
    run_steps = node._run_steps

    def timed_run_steps(count: int) -> bool:
        started = time.thread_time()
        try:
            return run_steps(count)
        finally:
            physics[0] += time.thread_time() - started

    node._sample_done = sampled  # type: ignore[method-assign]
    node._run_steps = timed_run_steps  # type: ignore[method-assign]
    timer = node.create_timer(duration / 3, block)
    received = sum(node.inputs.received.values())
    cpu, loop_cpu, start = time.process_time(), time.thread_time(), time.perf_counter()
    sim_node.spin(node, executor, lambda: time.perf_counter() - start >= duration)
    wall, cpu, loop_cpu = time.perf_counter() - start, time.process_time() - cpu, time.thread_time() - loop_cpu
    rt = node.realtime
    assert rt is not None
    steps = node.step_times.total_steps
    if "caught_up" in stall:
        window = (stall["start"], stall["caught_up"])
        stall_late = int(stall["late_caught_up"] - stall["late_start"])
    else:  # never caught up (or no stall): everything from the stall on counts as its window
        window = (stall.get("start", math.inf), math.inf)
        stall_late = rt.late_steps - int(stall.get("late_start", rt.late_steps))
    outside = [lag for when, lag in samples if not window[0] <= when <= window[1]]
    late = rt.late_steps - stall_late
    p50, p99, p999, pmax = node.step_times.percentiles((50, 99, 99.9, 100))
    return {
        "wall_s": wall,
        "simulated_s": node.now_s(),
        "real_time_factor": node.now_s() / wall,
        "steps": steps,
        "late_steps": late,  # outside the injected stall's window
        "late_per_10000": 1e4 * late / max(steps, 1),
        "late_steps_total": rt.late_steps,
        "late_per_10000_total": 1e4 * rt.late_steps / max(steps, 1),
        "lag_ms": _percentiles_ms(outside),
        "lag_ms_whole_run": _percentiles_ms([lag for _, lag in samples]),
        "lag_at_end_ms": 1e3 * rt.lag(node.sim.state.steps, time.perf_counter()),
        "samples": len(samples),
        "stall": {
            "injected_s": STALL_S if "end" in stall else None,
            "at_s": stall["start"] - start if "start" in stall else None,
            "late_steps": stall_late,
            "catch_up_s": stall["caught_up"] - stall["end"] if "caught_up" in stall else None,
        },
        "step_time_ms": {"p50": p50 * 1e3, "p99": p99 * 1e3, "p99.9": p999 * 1e3, "max": pmax * 1e3},
        "cpu_share": cpu / wall,  # of one core, this process (the node and its DDS threads)
        # the loop's own CPU time outside the physics (waits, callbacks, outputs, publishing), per
        # published sample: what pacing and publishing cost, little affected by other load
        "loop_cpu_us_per_sample": 1e6 * (loop_cpu - physics[0]) / max(len(samples), 1),
        "physics_cpu_us_per_step": 1e6 * physics[0] / max(steps, 1),
        "commands_received": sum(node.inputs.received.values()) - received,
        "commands_refused": node.inputs.refused,
        "sched_fifo": bool(scheduler) and scheduler[0] == getattr(os, "SCHED_FIFO", None),
    }


def bench_fast(sim_seconds: float, config: str, overrides: list[str]) -> dict:
    """``fast`` node recording to a temporary bag for ``sim_seconds`` simulated seconds."""
    with tempfile.TemporaryDirectory() as tmp:
        node = _node("fast", str(Path(tmp) / "bench.mcap"), config, overrides)
        executor = SingleThreadedExecutor()
        start = time.perf_counter()
        try:
            _spin_fast(node, executor, sim_seconds)
            wall = time.perf_counter() - start
        finally:
            if node in executor.get_nodes():
                executor.remove_node(node)
            node.close()
            node.destroy_node()
        size = sum(f.stat().st_size for f in Path(tmp).rglob("*") if f.is_file())
    return {"simulated_s": sim_seconds, "wall_s": wall, "real_time_factor": sim_seconds / wall, "bag_mb": size / 1e6}


def _spin_fast(node: SimNode, executor: SingleThreadedExecutor, sim_seconds: float) -> None:
    """The ``sim_node`` loop of a ``fast`` node until ``sim_seconds`` of node time."""
    sim_node.spin(node, executor, lambda: node.now_s() >= sim_seconds - 1e-9)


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
    hook = [0.0]
    if node.live is not None:
        publish = node.live.publish

        def timed_publish(out: Outputs) -> None:
            start = time.perf_counter()
            publish(out)
            hook[0] += time.perf_counter() - start

        node.live.publish = timed_publish  # type: ignore[method-assign]

    try:
        return (*_timed(lambda: _spin_fast(node, executor, sim_seconds)), hook[0], node.published)
    finally:
        if node in executor.get_nodes():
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


def run(realtime_seconds: float, fast_seconds: float, config: str | None, realtime_priority: int = 0) -> dict[str, Any]:
    """All three, in one ROS context on a private domain; ``realtime_seconds`` 0 skips the realtime run.

    SIGTERM ends it like Ctrl-C: the child processes of the realtime run are stopped either way.
    """
    config = config or str(st.default_config_path() or "")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    domain = random.SystemRandom().randint(1, 200)  # nothing else on the machine hears it, nor it them
    with sigterm_as_interrupt():
        rclpy.init(domain_id=domain)
        try:
            figures: dict[str, Any] = {
                "realtime": (bench_realtime(realtime_seconds, config, [], domain, realtime_priority)
                             if realtime_seconds > 0 else None)}
            fast, headless = [], []
            for _ in range(FAST_REPEATS):  # in turn, the fastest of each kept: other load only slows a run
                fast.append(bench_fast(fast_seconds, config, []))
                headless.append(bench_headless(fast_seconds, config, []))
            figures["fast_recording"] = max(fast, key=lambda f: f["real_time_factor"])
            figures["headless"] = max(headless, key=lambda f: f["real_time_factor"])
            figures["fast_runs_rtf"] = [f["real_time_factor"] for f in fast]
            figures["headless_runs_rtf"] = [f["real_time_factor"] for f in headless]
        finally:
            rclpy.try_shutdown()
    figures["fast_over_headless"] = (figures["fast_recording"]["real_time_factor"]
                                     / figures["headless"]["real_time_factor"])
    return figures


def report(figures: dict) -> list[str]:
    lines = []
    rt = figures["realtime"]
    if rt is not None:
        b, lag, whole, stall = rt["step_time_ms"], rt["lag_ms"], rt["lag_ms_whole_run"], rt["stall"]
        catch_up = (f"caught up {1e3 * stall['catch_up_s']:.0f} ms after it" if stall["catch_up_s"] is not None
                    else "not caught up by the end of the run" if stall["injected_s"] else "no stall injected")
        load = rt["load_average_1min"]
        lines += [
            f"realtime node   {rt['wall_s']:.0f} s wall beside drill-sim echo drill/state and a 100 Hz stiff_pi node "
            f"(load average {load['start']:.2f} -> {load['end']:.2f}), "
            + (f"SCHED_FIFO priority {rt['realtime_priority']}" if rt.get("sched_fifo")
               else "default scheduler" + (" (SCHED_FIFO refused)" if rt.get("realtime_priority") else ""))
            + f": RTF {rt['real_time_factor']:.3f}",
            f"                late steps {rt['late_steps']} of {rt['steps']} ({rt['late_per_10000']:.1f} per 10 000) "
            f"outside the injected stall; {rt['late_steps_total']} ({rt['late_per_10000_total']:.1f} per 10 000) "
            "with it",
            f"                lag p50 {lag['p50']:.2f} ms, p99 {lag['p99']:.2f} ms, max {lag['max']:.1f} ms outside "
            f"the stall (whole run: p99 {whole['p99']:.2f} ms, max {whole['max']:.0f} ms); at the end "
            f"{rt['lag_at_end_ms']:.1f} ms",
            f"                stall of {1e3 * (stall['injected_s'] or 0):.0f} ms (a blocking callback) at "
            f"{stall['at_s'] or 0:.0f} s: {stall['late_steps']} late steps, {catch_up}",
            f"                step time (batch mean) p50 {b['p50']:.2f} ms, p99 {b['p99']:.2f} ms, p99.9 "
            f"{b['p99.9']:.2f} ms, max {b['max']:.1f} ms",
            f"                CPU {100 * rt['cpu_share']:.0f} % of a core: physics {rt['physics_cpu_us_per_step']:.0f} µs "
            f"per step, the loop besides {rt['loop_cpu_us_per_sample']:.0f} µs per sample; "
            f"{rt['commands_received']} commands in, echo printed {rt['echo_states_printed']} states",
        ]
    f, h = figures["fast_recording"], figures["headless"]
    lines += [
        f"fast node       recording: RTF {f['real_time_factor']:.2f} ({f['bag_mb']:.1f} MB bag for "
        f"{f['simulated_s']:g} s)",
        f"headless        same rig, per publish period: RTF {h['real_time_factor']:.2f}",
        f"fast/headless   {100 * figures['fast_over_headless']:.0f} % (fastest of {len(figures.get('fast_runs_rtf', [1]))} "
        f"runs each, in turn; fast RTF {', '.join(f'{r:.2f}' for r in figures.get('fast_runs_rtf', []))}, headless "
        f"{', '.join(f'{r:.2f}' for r in figures.get('headless_runs_rtf', []))})",
    ]
    return lines
