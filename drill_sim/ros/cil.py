"""Controller in the loop on ROS: ``drill-sim cil`` and the ``cil_run`` fixture of :mod:`drill_sim.testing`.

Starts ``sim_node`` in lockstep and a controller as a separate process (one of ours by name,
or any command line), runs a :class:`~drill_sim.cil.scenario.Scenario`, records the bag, and
scores it (:func:`~drill_sim.cil.results.score_recording`). This module holds only the ROS
part: the processes, the harness node that relays their topics, and the run loop.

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
  of ``drill/state`` ramps down (ramp_down) and ``/diagnostics`` reports ``TRIPPED``;
* an external controller also finds the rig it runs against in its environment:
  ``$DRILL_SIM_CONFIG`` (config path, empty: defaults), ``$DRILL_SIM_SET`` (overrides, one per
  line) and ``$DRILL_SIM_RATE`` (control rate [Hz]).
"""

from __future__ import annotations

import os
import random
import shlex
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from drill_sim_msgs.msg import DrillState
from drill_sim_msgs.srv import Step
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64

from drill_sim.cil.results import CilResult, score_recording
from drill_sim.cil.scenario import Scenario, ScenarioError
from drill_sim.controllers import CONTROLLERS
from drill_sim.errors import DrillSimError
from drill_sim.stepping.schedule import HOOK_LOAD

START_TIMEOUT = 90.0  # wall s for the node and the controller's first answer
COMMAND_TOPICS = ("top_drive/torque_cmd", "top_drive/speed_cmd", "hook_load_cmd")


class HarnessError(DrillSimError):
    """The harness could not run the rig: a process did not start, connect or answer."""


def ros_env(domain: int) -> dict[str, str]:
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1")
    env.pop("ROS_LOCALHOST_ONLY", None)
    return env


def _ros_list(items: list[str]) -> str:
    return "[" + ", ".join(f"'{i}'" for i in items) + "]"


def controller_command(controller: str | list[str], scenario: Scenario, rate: float) -> list[str]:
    """Our controller by name, else the command line as given (a string is split like a shell)."""
    if isinstance(controller, str) and controller in CONTROLLERS:
        args = [sys.executable, "-m", "drill_sim.ros.controller_node", "--ros-args", "-p", f"controller:={controller}",
                "-p", f"rate:={float(rate)!r}", "-p", f"speed_setpoint:={float(scenario.setpoint(0.0))!r}"]
        if scenario.config_path is not None:
            args += ["-p", f"config:={scenario.config_path}"]
        if scenario.overrides:
            args += ["-p", f"set:={_ros_list(scenario.overrides)}"]
        return args
    return shlex.split(controller) if isinstance(controller, str) else list(controller)


class HarnessNode:
    """The harness's own rclpy node (private context): hears the rig and the controller, relays commands."""

    def __init__(self, domain: int, namespace: str = "/") -> None:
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
            for name in COMMAND_TOPICS[:2]]  # the drive commands a controller may send
        self.node.create_subscription(DiagnosticArray, "diagnostics", self._on_diag, reliable)
        self.out = {name: self.node.create_publisher(Float64, f"cil/{name}", reliable) for name in COMMAND_TOPICS}
        self.setpoint_pub = self.node.create_publisher(Float64, "top_drive/speed_setpoint", latched)
        self.step_client: Any = self.node.create_client(Step, "sim_node/step")
        self.param_client: Any = self.node.create_client(SetParameters, "sim_node/set_parameters")

    def command_publishers(self) -> int:
        return sum(sub.get_publisher_count() for sub in self.command_subs)

    def _on_diag(self, msg: Any) -> None:
        for status in msg.status:
            for kv in status.values:
                if kv.key == "watchdog":
                    self.watchdog.append(kv.value)

    def spin_until(self, done: Callable[[], object], timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while not done():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.005)
        return True

    def call(self, client: Any, request: Any, timeout: float = 60.0) -> Any:
        if not self.spin_until(client.service_is_ready, START_TIMEOUT):
            raise HarnessError(f"service {client.srv_name} not available")
        future = client.call_async(request)
        if not self.spin_until(future.done, timeout):
            raise HarnessError(f"no reply from {client.srv_name}")
        return future.result()

    def set_parameters(self, values: dict[str, float]) -> None:
        """A formation change: config keys set on the node between control periods."""
        params = [Parameter(name=key, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value))
                  for key, value in values.items()]
        reply = self.call(self.param_client, SetParameters.Request(parameters=params))
        bad = [r.reason for r in reply.results if not r.successful]
        if bad:
            raise ScenarioError(f"formation change refused: {'; '.join(bad)}")

    def send(self, name: str, value: float) -> None:
        self.out[name].publish(Float64(data=float(value)))

    def wait_for_state(self, count: int, timeout: float) -> bool:
        """Until more than ``count`` states have arrived (False after ``timeout`` wall seconds)."""
        return self.spin_until(lambda: len(self.states) > count, timeout)

    def publish_setpoint(self, value: float) -> None:
        self.setpoint_pub.publish(Float64(data=float(value)))

    def close(self) -> None:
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
    for name in COMMAND_TOPICS:
        sim_args += ["-r", f"{name}:=cil/{name}"]
    pushed = namespace.strip("/") != ""
    if pushed:
        sim_args += ["-r", f"__ns:=/{namespace.strip('/')}"]
    ctl_cmd = controller_command(controller, sc, rate)
    if pushed and isinstance(controller, str) and controller in CONTROLLERS:
        ctl_cmd += ["-r", f"__ns:=/{namespace.strip('/')}"]
    name = controller if isinstance(controller, str) and controller in CONTROLLERS else " ".join(ctl_cmd)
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
        harness = HarnessNode(domain, namespace)
        sp = sc.setpoint(0.0)
        harness.publish_setpoint(sp)
        ctl = subprocess.Popen(ctl_cmd, stdout=ctl_log, stderr=subprocess.STDOUT, env=env_ctl)
        if not harness.spin_until(lambda: harness.command_publishers() > 0 or ctl.poll() is not None, START_TIMEOUT):
            raise HarnessError(f"the controller created no top_drive/torque_cmd or speed_cmd publisher within "
                               f"{START_TIMEOUT:g} s\n{_tail(work / 'controller.log')}")
        harness.spin_until(lambda: harness.setpoint_pub.get_subscription_count() > 0, 5.0)  # optional for externals
        sim = subprocess.Popen(sim_args, stdout=sim_log, stderr=subprocess.STDOUT, env=env)
        if not harness.spin_until(lambda: harness.states, START_TIMEOUT):
            raise HarnessError(f"sim_node did not publish its initial state\n{_tail(work / 'sim_node.log')}")
        if not harness.spin_until(lambda: all(p.get_subscription_count() > 0 for p in harness.out.values()), 30):
            raise HarnessError("sim_node's remapped command inputs did not connect")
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
                harness.publish_setpoint(sp)
            wanted = sc.schedule.commands_at(t_now).get(HOOK_LOAD)
            count = len(harness.states)
            if wanted is not None and wanted != hook:
                hook = wanted
                harness.send("hook_load_cmd", hook)  # instead of this answer: the last torque holds 1 period
            else:
                harness.send(topic, value)
            if not harness.wait_for_state(count, 30):
                raise HarnessError(f"sim_node did not advance at t = {t_now:.3f} s\n{_tail(work / 'sim_node.log')}")
        if failure:
            end = min(total, t_now + after_failure)
            while t_now < end - 1e-9:
                periods = max(1, min(10, int(round((end - t_now) * rate))))
                reply = harness.call(harness.step_client, Step.Request(periods=periods))
                if not reply.success:
                    raise HarnessError(f"~/step failed: {reply.message}")
                t_now = reply.time  # the node's time: its states may still be on the way to us
            harness.spin_until(lambda: _stamp(harness.states[-1]) >= t_now - 1e-9, 10.0)
            harness.spin_until(lambda: any("TRIPPED" in w for w in harness.watchdog), 3.0)
        watchdog = list(harness.watchdog)
    finally:
        _terminate(ctl, 10.0)
        if harness is not None:
            harness.close()
        _terminate(sim, 30.0)  # SIGTERM first: the node closes its bag
        sim_log.close()
        ctl_log.close()
    scores = score_recording(bag, sc.score_from if sc.score_from < t_now else 0.0, namespace)  # a short run: scored whole
    return CilResult(name, str(sc.path), bag, t_now, scores, failure, watchdog,
                     _tail(work / "controller.log"))


def _tail(path: Path, n: int = 3000) -> str:
    try:
        return path.read_text(errors="replace")[-n:]
    except OSError:
        return ""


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
