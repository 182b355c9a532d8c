"""``drill-sim bench --soak MINUTES``: a bounded soak of the node under random valid command streams.

``sim_node`` runs as a child process in ``fast`` mode, recording to a temporary bag, in a
private ROS domain limited to localhost. This process plays a restless controller: bursts of
random valid commands (speed within ``[0, max_speed]``, torque within ``±max_torque/2`` with
occasional switches between the two modes, hook load around its initial value) at random
rates from 1 Hz to 1 kHz, every few seconds a random parameter update (formation, friction)
within bounds and now and then a ``~/reset``. Every 5 s it samples the node's resident set
(``/proc/<pid>/status``) and its ``diagnostics``. At the end it stops the node with SIGTERM and
reads the bag back. Figures, not assertions: the report is for the README, the run is not CI.
"""

from __future__ import annotations

from typing import Any

import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

SAMPLE_S = 5.0


@dataclass
class SoakFigures:
    minutes: float
    wall_s: float = 0.0
    simulated_s: float = 0.0
    commands_sent: int = 0
    commands_received: int = 0
    commands_refused: int = 0
    commands_lost: int = 0
    parameter_updates: int = 0
    parameter_rejections: int = 0
    resets: int = 0
    solver_errors: int = 0
    recording_error: str = ""
    diagnostics_levels: dict[str, int] = field(default_factory=dict)
    rss_mib: list[float] = field(default_factory=list)  # one sample per SAMPLE_S
    exit_code: int | None = None
    stop_s: float = 0.0  # SIGTERM to exit
    bag_messages: int = 0
    bag_mb: float = 0.0
    seed: int = 0

    @property
    def rss_drift_mib_per_min(self) -> float:
        """Least-squares slope of the resident set over the second half of the run."""
        half = self.rss_mib[len(self.rss_mib) // 2:]
        if len(half) < 3:
            return float("nan")
        n = len(half)
        xs = [i * SAMPLE_S / 60.0 for i in range(n)]
        mx, my = sum(xs) / n, sum(half) / n
        return sum((x - mx) * (y - my) for x, y in zip(xs, half)) / sum((x - mx) ** 2 for x in xs)


def _rss_mib(pid: int) -> float:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float("nan")


def soak(minutes: float, config: str | None = None, seed: int | None = None) -> SoakFigures:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64
    from std_srvs.srv import Trigger

    from drill_sim import config as cfg

    rig = cfg.load(config)
    td = rig.top_drive
    seed = random.SystemRandom().randrange(2**32) if seed is None else seed
    rng = random.Random(seed)
    figures = SoakFigures(minutes, seed=seed)
    domain = rng.randint(1, 200)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
    env.pop("ROS_LOCALHOST_ONLY", None)
    with tempfile.TemporaryDirectory(prefix="drill-sim-soak-") as tmp:
        bag = Path(tmp) / "soak"
        args = [sys.executable, "-m", "drill_sim.ros.sim_node", "--ros-args", "-p", "mode:=fast", "-p", f"record:={bag}"]
        if config:
            args += ["-p", f"config:={config}"]
        log = open(Path(tmp) / "sim_node.log", "wb")  # noqa: SIM115 - closed below
        proc = subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT, env=env)
        context = Context()
        rclpy.init(context=context, domain_id=domain)
        node = Node("soak_controller", context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        pubs = {name: node.create_publisher(Float64, name, reliable)
                for name in ("top_drive/speed_cmd", "top_drive/torque_cmd", "hook_load_cmd")}
        last: dict[str, dict[str, str]] = {}

        def on_diagnostics(msg: DiagnosticArray) -> None:
            status = msg.status[0]
            level = status.level if isinstance(status.level, int) else int.from_bytes(status.level, "little")
            name = {0: "OK", 1: "WARN", 2: "ERROR"}.get(level, str(level))
            figures.diagnostics_levels[name] = figures.diagnostics_levels.get(name, 0) + 1
            last["values"] = {kv.key: kv.value for kv in status.values}

        node.create_subscription(DiagnosticArray, "diagnostics", on_diagnostics, reliable)
        params: Any = node.create_client(SetParameters, "sim_node/set_parameters")
        reset: Any = node.create_client(Trigger, "sim_node/reset")
        try:
            deadline = time.monotonic() + 120
            while not (all(p.get_subscription_count() for p in pubs.values()) and params.service_is_ready()):
                if proc.poll() is not None or time.monotonic() > deadline:
                    raise RuntimeError(f"sim_node did not come up:\n{(Path(tmp) / 'sim_node.log').read_text()[-2000:]}")
                executor.spin_once(timeout_sec=0.1)
            start = time.monotonic()
            end = start + 60.0 * minutes
            next_sample = start
            next_change = start
            torque_mode = False
            while time.monotonic() < end and proc.poll() is None:
                now = time.monotonic()
                if now >= next_sample:
                    figures.rss_mib.append(_rss_mib(proc.pid))
                    next_sample += SAMPLE_S
                if now >= next_change:  # a random parameter update or reset every few seconds
                    next_change = now + rng.uniform(2.0, 8.0)
                    if rng.random() < 0.1:
                        reset.call_async(Trigger.Request())
                        figures.resets += 1
                    else:
                        key, value = rng.choice([
                            ("bit.rgd.intrinsic_specific_energy", rng.uniform(40e6, 200e6)),
                            ("contact.kinetic_friction", rng.uniform(0.1, 0.3)),
                            ("bit.rgd.friction", rng.uniform(0.3, 0.9)),
                            ("top_drive.speed_kp", rng.uniform(1e4, 5e4)),
                        ])
                        params.call_async(SetParameters.Request(parameters=[Parameter(
                            name=key, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value))]))
                        figures.parameter_updates += 1
                rate = 10 ** rng.uniform(0.0, 3.0)  # 1 Hz .. 1 kHz
                burst = max(1, int(rate * rng.uniform(0.2, 1.0)))
                if rng.random() < 0.05:
                    torque_mode = not torque_mode
                for _ in range(burst):
                    if torque_mode:
                        pubs["top_drive/torque_cmd"].publish(Float64(data=rng.uniform(-0.5, 0.5) * td.max_torque))
                    else:
                        pubs["top_drive/speed_cmd"].publish(Float64(data=rng.uniform(0.0, 0.5) * td.max_speed))
                    if rng.random() < 0.05:
                        pubs["hook_load_cmd"].publish(Float64(data=td.initial_hook_load + rng.uniform(-1e5, 5e4)))
                        figures.commands_sent += 1
                    figures.commands_sent += 1
                    pause = time.monotonic() + 1.0 / rate
                    while time.monotonic() < pause:
                        executor.spin_once(timeout_sec=max(0.0, min(0.01, pause - time.monotonic())))
            figures.wall_s = time.monotonic() - start
            time.sleep(2.0)  # the last diagnostics
            for _ in range(30):
                executor.spin_once(timeout_sec=0.05)
        finally:
            stopped = time.monotonic()
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
            try:
                figures.exit_code = proc.wait(30)
            except subprocess.TimeoutExpired:
                proc.kill()
                figures.exit_code = proc.wait(10)
            figures.stop_s = time.monotonic() - stopped
            executor.shutdown(timeout_sec=1.0)
            node.destroy_node()
            rclpy.shutdown(context=context)
            log.close()
        values = last.get("values", {})
        figures.simulated_s = float(values.get("sim_time_s", "nan"))
        for key in ("commands_received", "commands_refused", "commands_lost", "parameter_rejections",
                    "solver_errors"):
            setattr(figures, key, int(values.get(key, "0")))
        figures.recording_error = values.get("recording_error", "")
        from rosbags.highlevel import AnyReader

        with AnyReader([bag]) as reader:
            figures.bag_messages = sum(1 for _ in reader.messages())
        figures.bag_mb = sum(f.stat().st_size for f in bag.rglob("*") if f.is_file()) / 1e6
    return figures


def report(f: SoakFigures) -> str:
    rss = [v for v in f.rss_mib if v == v]
    return "\n".join([
        f"soak            {f.wall_s / 60:.1f} min wall, {f.simulated_s:.0f} s simulated (RTF "
        f"{f.simulated_s / f.wall_s if f.wall_s else float('nan'):.2f}), seed {f.seed}",
        f"commands        {f.commands_sent} sent, {f.commands_received} received, {f.commands_lost} lost, "
        f"{f.commands_refused} refused",
        f"parameters      {f.parameter_updates} updates, {f.parameter_rejections} rejected; {f.resets} resets",
        f"node RSS        start {rss[0] if rss else float('nan'):.0f} MiB, peak {max(rss) if rss else float('nan'):.0f} "
        f"MiB, end {rss[-1] if rss else float('nan'):.0f} MiB, drift {f.rss_drift_mib_per_min:+.2f} MiB/min "
        "(second half)",
        f"errors          {f.solver_errors} solver errors, recording: {f.recording_error or 'ok'}; diagnostics "
        + ", ".join(f"{k} {v}" for k, v in sorted(f.diagnostics_levels.items())),
        f"stop            SIGTERM -> exit {f.exit_code} in {f.stop_s:.2f} s; bag {f.bag_messages} messages, "
        f"{f.bag_mb:.1f} MB, all read back",
    ])


def as_json(f: SoakFigures) -> str:
    return json.dumps({**asdict(f), "rss_drift_mib_per_min": f.rss_drift_mib_per_min}, indent=2)
