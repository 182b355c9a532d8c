"""Controller in the loop: ``drill-sim cil`` and :mod:`drill_sim.testing`.

Starts ``sim_node`` in lockstep and a controller as a separate process (one of ours by name,
or any command line), runs a scenario, records the bag, and scores it.

Wiring (all in a private ROS domain, discovery limited to localhost):

* the controller sees the rig's ordinary topics (``drill/state``, ``bit/rpm``,
  ``top_drive/speed``, ...) and the driller's setpoint ``top_drive/speed_setpoint`` (Float64,
  rad/s, transient-local, published by the harness); it publishes ``top_drive/torque_cmd`` or
  ``top_drive/speed_cmd`` as it would on a rig, one command per state;
* ``sim_node``'s command inputs are remapped to ``cil/...``; the harness relays each
  controller command there. The relay is what makes the run deterministic: a lockstep node
  advances one control period per command after its latest state, so the harness must be the
  only sender. A hook-load change (scenario) is sent *instead of* the controller's answer to
  that state (the torque then in force is held one more period, 10 ms); formation changes are
  parameter changes (``bit.rgd.*`` ...), applied between periods, which never advance the rig.
  The setpoint for the next state is published before the command that produces it is relayed.
* the harness notices a controller that exits ("controller exited with code 1 at t = ...") or
  answers nothing for ``silence`` wall seconds ("controller silent since t = ..."); then it
  keeps the rig going with ``~/step`` so that the node's watchdog (``watchdog.timeout``,
  ``watchdog.action``) acts on simulated time and shows in the bag: ``top_drive_speed_cmd``
  of ``drill/state`` ramps down (ramp_down) and ``/diagnostics`` reports ``TRIPPED``.

Scenario file (YAML)::

    description: ...
    config: default.yaml            # relative to the scenario file, or config/ of this install
    set: [sections.0.length=1200]   # overrides
    duration: 30                    # s (``--duration`` overrides)
    score_from: 10                  # s: scores over [score_from, end] (start-up excluded)
    commands:                       # drill_sim.stepping.schedule entries: top_drive_speed/_rpm, hook_load
      - {time: 0, top_drive_speed: 3.0}
    formation:                      # parameter changes at a time
      - {time: 15, set: {bit.rgd.intrinsic_specific_energy: 1.6e8}}
"""

from __future__ import annotations

import math
import os
import random
import shlex
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from drill_sim import config as cfg
from drill_sim.errors import DrillSimError
from drill_sim.io.resources import config_dir
from drill_sim.io.topics import qualify
from drill_sim.stepping.schedule import HOOK_LOAD, SPEED, Schedule

OUR_CONTROLLERS = ("stiff_pi", "soft_torque", "soft_speed", "ztorque")
SCORE_KEYS = ("stick_slip_severity", "stick_time", "mean_rop", "peak_surface_torque", "energy")
SCORE_UNITS = {"stick_slip_severity": "-", "stick_time": "s", "mean_rop": "m/h", "peak_surface_torque": "kN·m",
               "energy": "MJ"}
START_TIMEOUT = 90.0  # wall s for the node and the controller's first answer


class CilError(DrillSimError):
    pass


@dataclass
class Scenario:
    path: Path
    description: str
    config_path: Path | None
    overrides: list[str]
    duration: float
    score_from: float
    schedule: Schedule
    formation: list[tuple[float, dict[str, Any]]]

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Scenario:
        path = Path(path)
        if not path.is_file():
            raise CilError(f"{path}: scenario file not found")
        data = cfg.read_yaml(path, CilError) or {}
        if not isinstance(data, dict):
            raise CilError(f"{path}: a scenario is a mapping")
        unknown = set(data) - {"description", "config", "set", "duration", "score_from", "commands", "formation"}
        if unknown:
            raise CilError(f"{path}: unknown key(s) {', '.join(sorted(unknown))}")
        config_path = None
        if data.get("config"):
            if not isinstance(data["config"], str):
                raise CilError(f"{path}: config: {data['config']!r} is not a file name")
            config_path = path.parent / data["config"]
            if not config_path.is_file():
                config_path = config_dir() / data["config"]
        schedule = Schedule.from_entries(data.get("commands"), str(path))
        if any(p.channel not in (SPEED, HOOK_LOAD) for p in schedule.setpoints):
            raise CilError(f"{path}: commands: only top_drive_speed/top_drive_rpm and hook_load (the controller "
                           "commands the drive)")
        formation = []
        if not isinstance(data.get("formation") or [], list):
            raise CilError(f"{path}: formation: expected a list of {{time: T, set: {{key: value}}}}")
        for i, item in enumerate(data.get("formation") or []):
            if not isinstance(item, dict) or "time" not in item or not isinstance(item.get("set"), dict):
                raise CilError(f"{path}: formation[{i}]: expected {{time: T, set: {{key: value}}}}")
            values = {}
            for key, value in item["set"].items():
                try:
                    values[str(key)] = float(value)  # YAML reads 1.6e8 (no dot) as a string
                except (TypeError, ValueError):
                    raise CilError(f"{path}: formation[{i}].set.{key}: {value!r} is not a number") from None
            formation.append((_seconds(item["time"], f"{path}: formation[{i}].time", zero=True), values))
        overrides = data.get("set") or []
        if not isinstance(overrides, list) or not all(isinstance(o, str) for o in overrides):
            raise CilError(f"{path}: set: expected a list of key=value strings")
        scenario = cls(path, str(data.get("description", "")), config_path, overrides,
                       _seconds(data.get("duration", 30.0), f"{path}: duration"),
                       _seconds(data.get("score_from", 0.0), f"{path}: score_from", zero=True), schedule,
                       sorted(formation, key=lambda f: f[0]))
        scenario.config()  # refuse a bad config now
        return scenario

    def config(self) -> cfg.Config:
        return cfg.load(self.config_path, self.overrides)

    def setpoint(self, t: float) -> float:
        """The driller's drive-speed setpoint at ``t`` [rad/s] (0 before the first entry)."""
        return self.schedule.commands_at(t).get(SPEED, 0.0)


def _seconds(value: Any, where: str, zero: bool = False) -> float:
    """A scenario time: a finite number of seconds, > 0 (or >= 0 with ``zero``)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise CilError(f"{where}: {value!r} is not a number of seconds")
    number = float(value)
    if not math.isfinite(number) or number < 0 or (number == 0 and not zero):
        raise CilError(f"{where}: {value!r} must be a {'non-negative' if zero else 'positive'} number of seconds")
    return number


@dataclass
class CilResult:
    controller: str
    scenario: str
    bag: Path
    duration: float  # simulated s actually run
    scores: dict[str, float]
    failure: str | None = None  # "controller exited with code 1 at t = ..." / "controller silent since t = ..."
    watchdog: list[str] = field(default_factory=list)  # diagnostics watchdog states seen after a failure
    log: str = ""

    def __getattr__(self, name: str) -> Any:
        scores = self.__dict__.get("scores", {})
        if name in scores:
            return scores[name]
        raise AttributeError(name)


def ros_env(domain: int) -> dict[str, str]:
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
    env.pop("ROS_LOCALHOST_ONLY", None)
    return env


def _ros_list(items: list[str]) -> str:
    return "[" + ", ".join(f"'{i}'" for i in items) + "]"


def controller_command(controller: str | list[str], scenario: Scenario, rate: float) -> list[str]:
    """Our controller by name, else the command line as given (a string is split like a shell)."""
    if isinstance(controller, str) and controller in OUR_CONTROLLERS:
        args = [sys.executable, "-m", "drill_sim.ros.controller_node", "--ros-args", "-p", f"controller:={controller}",
                "-p", f"rate:={float(rate)!r}", "-p", f"speed_setpoint:={float(scenario.setpoint(0.0))!r}"]
        if scenario.config_path is not None:
            args += ["-p", f"config:={scenario.config_path}"]
        if scenario.overrides:
            args += ["-p", f"set:={_ros_list(scenario.overrides)}"]
        return args
    return shlex.split(controller) if isinstance(controller, str) else list(controller)


def _scores(bag: Path, start: float, namespace: str = "/") -> dict[str, float]:
    from drill_sim.analysis import metrics as m
    from drill_sim.analysis.rundata import from_bag
    from drill_sim.io.reader import read_bag

    run = from_bag(bag)
    keep = run.time >= start - 1e-9
    t, om = run.time[keep], run.bit_speed[keep]
    name = qualify("drill/state", namespace).strip("/")
    state = read_bag(bag, [name])[name]
    st = np.asarray(state.time)
    sel = st >= start - 1e-9
    power = np.asarray(state.fields["motor_torque"])[sel] * np.asarray(state.fields["top_drive_speed"])[sel]
    ts = st[sel]
    energy = float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(ts))) if ts.size > 1 else math.nan
    torque = run.surface_torque[keep]
    return {
        "stick_slip_severity": m.severity(om),
        "stick_time": m.stick_time(t, om, run.threshold),
        "mean_rop": float(np.nanmean(run.rop[keep])) * 3600.0,
        "peak_surface_torque": float(np.nanmax(np.abs(torque))) / 1e3,
        "energy": energy / 1e6,
    }


class _Harness:
    def __init__(self, domain: int, namespace: str = "/") -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from diagnostic_msgs.msg import DiagnosticArray
        from drill_sim_msgs.msg import DrillState
        from drill_sim_msgs.srv import Step
        from rcl_interfaces.srv import SetParameters
        from std_msgs.msg import Float64

        self.Float64, self.Step, self.SetParameters = Float64, Step, SetParameters
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain)
        # in the rig's namespace, so every relative name (topics, sim_node/step) resolves where the rig is
        self.node = Node("cil_harness", context=self.context, namespace=namespace)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.states: list[Any] = []
        self.commands: list[tuple[str, float]] = []
        self.watchdog: list[str] = []
        self.node.create_subscription(DrillState, "drill/state", self.states.append, QoSProfile(
            depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.command_subs = [
            self.node.create_subscription(Float64, name, lambda msg, n=name: self.commands.append((n, msg.data)),
                                          reliable)
            for name in ("top_drive/torque_cmd", "top_drive/speed_cmd")]
        self.node.create_subscription(DiagnosticArray, "diagnostics", self._on_diag, reliable)
        self.out = {name: self.node.create_publisher(Float64, f"cil/{name}", reliable)
                    for name in ("top_drive/torque_cmd", "top_drive/speed_cmd", "hook_load_cmd")}
        self.setpoint_pub = self.node.create_publisher(Float64, "top_drive/speed_setpoint", latched)
        self.step_client = self.node.create_client(Step, "sim_node/step")
        self.param_client = self.node.create_client(SetParameters, "sim_node/set_parameters")

    def command_publishers(self) -> int:
        return sum(sub.get_publisher_count() for sub in self.command_subs)

    def _on_diag(self, msg: Any) -> None:
        for status in msg.status:
            for kv in status.values:
                if kv.key == "watchdog":
                    self.watchdog.append(kv.value)

    def spin_until(self, done, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while not done():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.005)
        return True

    def call(self, client: Any, request: Any, timeout: float = 60.0) -> Any:
        if not self.spin_until(client.service_is_ready, START_TIMEOUT):
            raise CilError(f"service {client.srv_name} not available")
        future = client.call_async(request)
        if not self.spin_until(future.done, timeout):
            raise CilError(f"no reply from {client.srv_name}")
        return future.result()

    def set_parameters(self, values: dict[str, Any]) -> None:
        from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue

        params = []
        for key, value in values.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise CilError(f"formation: {key}: {value!r} is not a number")
            params.append(Parameter(name=key, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                                   double_value=float(value))))
        reply = self.call(self.param_client, self.SetParameters.Request(parameters=params))
        bad = [r.reason for r in reply.results if not r.successful]
        if bad:
            raise CilError(f"formation change refused: {'; '.join(bad)}")

    def send(self, name: str, value: float) -> None:
        self.out[name].publish(self.Float64(data=float(value)))

    def close(self) -> None:
        import rclpy

        if self.context.ok():
            self.executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
            rclpy.shutdown(context=self.context)


def _stamp(state: Any) -> float:
    return state.header.stamp.sec + 1e-9 * state.header.stamp.nanosec


def run(controller: str | list[str], scenario: str | os.PathLike[str] | Scenario, *, duration: float | None = None,
        out: str | os.PathLike[str] | None = None, rate: float = 100.0, watchdog_timeout: float = 0.5,
        watchdog_action: str = "ramp_down", silence: float = 5.0, after_failure: float = 2.0,
        domain: int | None = None, namespace: str = "/") -> CilResult:
    """Run ``controller`` (a name of ours or a command line) on ``scenario``; returns the scores.

    ``after_failure``: simulated seconds the rig keeps running (``~/step``) after the controller
    crashed or went silent, so the watchdog acts; ``out``: bag directory (default: a temporary
    directory kept after the run); ``namespace``: where the rig, our controllers and the harness
    live (an external controller command line must push itself there, ``-r __ns:=...``).
    """
    sc = scenario if isinstance(scenario, Scenario) else Scenario.load(scenario)
    total = sc.duration if duration is None else float(duration)
    domain = domain or random.SystemRandom().randint(1, 200)
    work = Path(tempfile.mkdtemp(prefix="drill-sim-cil-"))
    bag = Path(out) if out is not None else work / "bag"
    env = ros_env(domain)
    sim_args = [str(Path(sys.executable).parent / "sim_node"), "--ros-args", "-p", "mode:=lockstep",
                "-p", f"record:={bag}", "-p", f"control_period:={1.0 / rate!r}", "-p", f"publish_rate:={float(rate)!r}",
                "-p", f"watchdog.timeout:={float(watchdog_timeout)!r}", "-p", f"watchdog.action:={watchdog_action}"]
    if sc.config_path is not None:
        sim_args += ["-p", f"config:={sc.config_path}"]
    sim_args += ["-p", f"set:={_ros_list(sc.overrides + ['top_drive.initial_speed_cmd=0'])}"]
    for name in ("top_drive/torque_cmd", "top_drive/speed_cmd", "hook_load_cmd"):
        sim_args += ["-r", f"{name}:=cil/{name}"]
    pushed = namespace.strip("/") != ""
    if pushed:
        sim_args += ["-r", f"__ns:=/{namespace.strip('/')}"]
    ctl_cmd = controller_command(controller, sc, rate)
    if pushed and isinstance(controller, str) and controller in OUR_CONTROLLERS:
        ctl_cmd += ["-r", f"__ns:=/{namespace.strip('/')}"]
    name = controller if isinstance(controller, str) and controller in OUR_CONTROLLERS else " ".join(ctl_cmd)
    env_ctl = dict(env, DRILL_SIM_CONFIG=str(sc.config_path or ""), DRILL_SIM_SET="\n".join(sc.overrides),
                   DRILL_SIM_RATE=f"{rate:g}")
    sim_log, ctl_log = open(work / "sim_node.log", "wb"), open(work / "controller.log", "wb")  # noqa: SIM115
    harness = None
    ctl = None
    sim = None
    failure = None
    t_now = 0.0
    try:
        # order matters for determinism: the controller's command publisher must be matched to
        # the harness before the rig's first (latched) state reaches the controller
        harness = _Harness(domain, namespace)
        sp = sc.setpoint(0.0)
        harness.setpoint_pub.publish(harness.Float64(data=sp))
        ctl = subprocess.Popen(ctl_cmd, stdout=ctl_log, stderr=subprocess.STDOUT, env=env_ctl)
        if not harness.spin_until(lambda: harness.command_publishers() > 0 or ctl.poll() is not None, START_TIMEOUT):
            raise CilError(f"the controller created no top_drive/torque_cmd or speed_cmd publisher within "
                           f"{START_TIMEOUT:g} s\n{_tail(work / 'controller.log')}")
        harness.spin_until(lambda: harness.setpoint_pub.get_subscription_count() > 0, 5.0)  # optional for externals
        sim = subprocess.Popen(sim_args, stdout=sim_log, stderr=subprocess.STDOUT, env=env)
        if not harness.spin_until(lambda: harness.states, START_TIMEOUT):
            raise CilError(f"sim_node did not publish its initial state\n{_tail(work / 'sim_node.log')}")
        if not harness.spin_until(lambda: all(p.get_subscription_count() > 0 for p in harness.out.values()), 30):
            raise CilError("sim_node's remapped command inputs did not connect")
        hook = None
        formation = list(sc.formation)
        period = 1.0 / rate
        timeout = START_TIMEOUT
        while True:
            state = harness.states[-1]
            t_now = _stamp(state)
            if t_now >= total - 1e-9:
                break
            deadline = time.monotonic() + timeout
            while not harness.commands:
                if ctl.poll() is not None:
                    failure = f"controller exited with code {ctl.returncode} at t = {t_now:.3f} s"
                    break
                if time.monotonic() > deadline:
                    failure = f"controller silent since t = {t_now:.3f} s (no command for {timeout:g} s wall time)"
                    break
                harness.executor.spin_once(timeout_sec=0.002)
            if failure:
                break
            timeout = silence
            topic, value = harness.commands.pop(0)
            harness.commands.clear()  # one answer per state; extras are not relayed
            while formation and formation[0][0] <= t_now + 1e-9:
                harness.set_parameters(formation.pop(0)[1])
            nxt = t_now + period
            new_sp = sc.setpoint(nxt)
            if new_sp != sp:
                sp = new_sp
                harness.setpoint_pub.publish(harness.Float64(data=sp))
            wanted = sc.schedule.commands_at(t_now).get(HOOK_LOAD)
            count = len(harness.states)
            if wanted is not None and wanted != hook:
                hook = wanted
                harness.send("hook_load_cmd", hook)  # instead of this answer: the last torque holds 1 period
            else:
                harness.send(topic, value)
            if not harness.spin_until(lambda: len(harness.states) > count, 30):
                raise CilError(f"sim_node did not advance at t = {t_now:.3f} s\n{_tail(work / 'sim_node.log')}")
        if failure:
            end = min(total, t_now + after_failure)
            while _stamp(harness.states[-1]) < end - 1e-9:
                periods = max(1, min(10, int(round((end - _stamp(harness.states[-1])) * rate))))
                reply = harness.call(harness.step_client, harness.Step.Request(periods=periods))
                if not reply.success:
                    raise CilError(f"~/step failed: {reply.message}")
            harness.spin_until(lambda: any("TRIPPED" in w for w in harness.watchdog), 3.0)
            t_now = _stamp(harness.states[-1])
        watchdog = list(harness.watchdog)
    finally:
        _terminate(ctl, 10.0)
        if harness is not None:
            harness.close()
        _terminate(sim, 30.0)  # SIGTERM first: the node closes its bag
        sim_log.close()
        ctl_log.close()
    scores = _scores(bag, sc.score_from if sc.score_from < t_now else 0.0, namespace)  # a short run: scored whole
    return CilResult(name, str(sc.path), bag, t_now, scores, failure, watchdog,
                     _tail(work / "controller.log"))


def _tail(path: Path, n: int = 3000) -> str:
    try:
        return path.read_text(errors="replace")[-n:]
    except OSError:
        return ""


def table(results: list[CilResult]) -> str:
    """Scores side by side (first column: the first result, e.g. the baseline)."""
    head = ["score", *[r.controller for r in results]]
    rows = [head]
    for key in SCORE_KEYS:
        rows.append([f"{key} [{SCORE_UNITS[key]}]", *[f"{r.scores[key]:.4g}" for r in results]])
    widths = [max(len(row[i]) for row in rows) for i in range(len(head))]
    lines = ["  ".join(cell.ljust(w) if i == 0 else cell.rjust(w) for i, (cell, w) in enumerate(zip(row, widths)))
             for row in rows]
    for r in results:
        if r.failure:
            lines.append(f"{r.controller}: {r.failure}; watchdog: {r.watchdog[-1] if r.watchdog else 'not reported'}")
    return "\n".join(lines)


def _terminate(proc: subprocess.Popen | None, grace: float) -> None:
    """SIGTERM, then SIGKILL after ``grace`` seconds, for a child still running."""
    if proc is None or proc.poll() is not None:
        return
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(grace)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(5)
