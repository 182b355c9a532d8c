"""``sim_node``: the drillstring simulator as a ROS 2 node.

A thin adapter over :class:`~drill_sim.stepping.simulator.Simulator`: it turns command
topics into ``set_*_command`` calls, time into ``step()`` calls, ``outputs()`` into
messages, ROS parameters into ``retune()``; it does no physics of its own. All topic names
are relative (``--ros-args -r __ns:=/rig1`` moves a whole rig). The node has its own clock,
*node time* = simulated time, kept monotonic across ``~/reset`` (a reset restarts the rig one
publish period later on the same clock, so stamps, ``/clock`` and the bag never go back).

Modes (parameter ``mode``):

* ``realtime``: a timer at the publish rate; each tick steps the physics in a catch-up batch
  up to the wall time (rclpy timers jitter by milliseconds, so one step per tick would drift),
  publishing every sample whose time was crossed. Late steps are counted and the lag is
  reported and warned about, never hidden.
* ``fast``: steps as fast as it can, one publish period at a time, publishing ``/clock`` and
  every topic, and lets the executor run queued callbacks (commands, services) in between.
* ``lockstep``: advances one control period only when asked: on ``~/step`` (``periods``
  control periods), or when a command (valid or refused) arrives after the latest published
  state, so a controller answering each state with one command gets identical results on
  every run. ``/clock`` is published after each advance.

Recording (parameter ``record``): a rosbag2/MCAP bag via
:class:`~drill_sim.io.recorder.BagRecorder`: every command as received (refused ones
included, stamped with the node time at receipt), every published sample, and the resolved
config on ``drill_sim/config`` at t = 0, after every accepted parameter change and after
every reset (each message is the whole config then in force).

Live view (parameter ``foxglove_port``, off by default): a Foxglove WebSocket server in the
node's process (:mod:`drill_sim.ros.live`), so Foxglove shows the rig with no ROS install on
its side; clients' commands, service calls and parameter updates take the ROS paths.

Stopping: SIGINT and SIGTERM only set a flag (rclpy's own handlers are not installed, so no
exception can land in the middle of a bag write); the spin loop sees it within 50 ms, the
bag is closed with its index and ``metadata.yaml``. A second signal aborts at once.
"""

from __future__ import annotations

import math
import signal
import sys
import time
from dataclasses import replace
from typing import Any

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from std_msgs.msg import Float64, String
from std_srvs.srv import Trigger

from drill_sim import config as cfg
from drill_sim.errors import DrillSimError, SolverError
from drill_sim.io import topics as t
from drill_sim.io.errors import BagError
from drill_sim.io.messages import seconds_to_ns
from drill_sim.io.recorder import BagRecorder
from drill_sim.ros import conversions as conv
from drill_sim.ros import diagnostics as diag
from drill_sim.ros import live
from drill_sim.ros import settings as st
from drill_sim.ros.commands import CommandInputs
from drill_sim.ros.runtime_params import RuntimeParameters, declare_start_values
from drill_sim.ros.timing import RateMeter, RealtimeClock, StepTimes
from drill_sim.ros.watchdog import Watchdog
from drill_sim.outputs import Outputs
from drill_sim.stepping.run import StopRequest
from drill_sim.stepping.simulator import Simulator

NODE_NAME = "sim_node"
DIAGNOSTICS_PERIOD_S = 1.0  # wall clock
LAG_WARN_S = 0.25  # realtime: warn when this far behind the wall clock
BATCH_BUDGET_S = 0.05  # realtime: longest catch-up batch before callbacks get a turn
LOG_THROTTLE_S = 5.0


class SimNode(Node):
    """The simulated rig on ROS. Construct after ``rclpy.init``; call :meth:`close` when done."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.settings = st.declare(self)
        config = declare_start_values(self, st.load_config(self.settings))
        self.sim = Simulator(config)
        dt = self.sim.dt
        rate = self.settings.publish_rate or config.output.rate
        self.decimation = max(1, int(round(1.0 / (rate * dt))))
        self.publish_period = self.decimation * dt
        control = self.settings.control_period or self.publish_period
        self.control_steps = max(1, int(round(control / dt)))
        self.mode = self.settings.mode
        self._offset = 0.0  # node time = offset + simulated time
        self._custom = conv.custom_messages()
        # Foxglove without ROS; started before the bag is opened, so a port in use leaves no bag
        self.live = live.start(self) if self.settings.foxglove_port else None
        self.recorder = self._open_recorder(config)
        self.step_times = StepTimes()
        self.rate = RateMeter(0.0)
        self.realtime: RealtimeClock | None = None
        self.watchdog = Watchdog(self.settings.watchdog_timeout, self.settings.watchdog_action,
                                 self.settings.watchdog_ramp_rate)
        self.solver_errors, self.last_error, self.failing = 0, "", False
        self.published = 0
        self._awaiting_command = False  # lockstep: a state is out, the next command advances
        self._last_warn: dict[str, float] = {}
        self._last_outputs = self._outputs()
        self._create_publishers()
        self.inputs = CommandInputs(self, lambda: self.sim, self.now_s, self.recorder, self._on_command)
        self.parameters = RuntimeParameters(self, self.sim, self._config_changed)
        self.create_service(Trigger, "~/reset", self._on_reset)
        if self._custom is not None:
            self.create_service(self._custom[1].Step, "~/step", self._on_step)
        else:
            self.get_logger().warning("drill_sim_msgs is not importable: drill/state, lateral/state and ~/step are "
                                      "disabled (build it with scripts/install_msgs.sh)")
        self.create_timer(DIAGNOSTICS_PERIOD_S, self._publish_diagnostics)
        self._publish(self._last_outputs)  # the initial state, t = 0
        if self.mode is st.Mode.REALTIME:
            # ticks at a quarter of the publish period: a step due just after a tick then waits
            # ~publish_period/4 + timer jitter, well inside the one-period lateness bound
            self.create_timer(self.publish_period / 4, self._realtime_tick)
        self.get_logger().info(
            f"{self.mode.value} mode, dt {dt * 1e3:g} ms, publishing every {self.publish_period * 1e3:g} ms"
            + (f", control period {self.control_steps * dt * 1e3:g} ms" if self.mode is st.Mode.LOCKSTEP else "")
            + f", {self.sim.model.n_nodes} nodes, recording to "
            + (str(self.recorder.directory) if self.recorder else "nothing")
            + (f", live view at {self.live.url} (Foxglove WebSocket)" if self.live else ""))

    # ------------------------------------------------------------------ set-up

    def _open_recorder(self, config: cfg.Config) -> BagRecorder | None:
        if self.settings.record is None:
            return None
        recorder = BagRecorder(self.settings.record, namespace=self.get_namespace()).open()
        recorder.write_config(cfg.dump(config), 0.0)
        return recorder

    def _create_publishers(self) -> None:
        out = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        state = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)  # a late controller gets the last state
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._scalar_pubs = {
            name: self.create_publisher(WrenchStamped if name == t.BIT_WRENCH.name else Float64, name, out)
            for name in (t.BIT_RPM.name, t.BIT_WOB.name, t.BIT_TOB.name, t.TOP_DRIVE_SPEED.name,
                         t.TOP_DRIVE_TORQUE.name, t.HOOK_LOAD.name, t.BIT_WRENCH.name)
        }
        self._state_pub = self._lateral_pub = None
        if self._custom is not None:
            msg = self._custom[0]
            self._state_pub = self.create_publisher(msg.DrillState, t.DRILL_STATE_TOPIC.name, state)
            self._lateral_pub = self.create_publisher(msg.LateralState, t.LATERAL_STATE_TOPIC.name, out)
        self._diag_pub = self.create_publisher(DiagnosticArray, "diagnostics", out)
        self._config_pub = self.create_publisher(String, t.CONFIG.name, latched)
        self._config_pub.publish(conv.string(cfg.dump(self.sim.config)))
        self._clock_pub = (self.create_publisher(Clock, "/clock", out)
                           if self.mode in (st.Mode.FAST, st.Mode.LOCKSTEP) else None)

    # ------------------------------------------------------------------ time and publishing

    def now_s(self) -> float:
        """Node time [s]: simulated time, monotonic across resets."""
        return self._offset + self.sim.time

    def _outputs(self) -> Outputs:
        out = self.sim.outputs()
        return replace(out, time=out.time + self._offset) if self._offset else out

    def _publish(self, out: Outputs, record: bool = True) -> None:
        if self._clock_pub is not None:
            self._clock_pub.publish(conv.clock(out.time))
        messages = conv.scalar_messages(out)
        for name, msg in messages.items():
            self._scalar_pubs[name].publish(msg)
        if self._custom is not None:
            messages[t.LATERAL_STATE_TOPIC.name] = conv.lateral_state(self._custom[0], out)
            messages[t.DRILL_STATE_TOPIC.name] = conv.drill_state(self._custom[0], out)
            self._lateral_pub.publish(messages[t.LATERAL_STATE_TOPIC.name])
            self._state_pub.publish(messages[t.DRILL_STATE_TOPIC.name])
        if record and self.recorder is not None:
            if self._custom is not None:  # what was published, serialised once in C
                self.recorder.write_serialized(seconds_to_ns(out.time),
                                               [(name, serialize_message(msg)) for name, msg in messages.items()])
            else:
                self.recorder.write_outputs(out)
        if self.live is not None:
            self.live.publish(out)
        self.published += 1
        self._awaiting_command = True

    def _warn_throttled(self, key: str, text: str) -> None:
        now = time.monotonic()
        if now - self._last_warn.get(key, -math.inf) >= LOG_THROTTLE_S:
            self._last_warn[key] = now
            self.get_logger().warning(text)

    # ------------------------------------------------------------------ stepping

    def _run_steps(self, count: int) -> bool:
        """``count`` physics steps in one :meth:`Simulator.advance` batch, timed.

        On a :class:`SolverError` the simulator keeps its last good state (the steps before the
        failing one are kept) and False is returned; the error goes to the log and diagnostics.
        """
        first, start = self.sim.state.steps, time.perf_counter()
        try:
            self.sim.advance(count * self.sim.dt)
        except SolverError as err:
            self.solver_errors += 1
            self.last_error = str(err)
            self.failing = True
            self._warn_throttled("solver", f"solver error, keeping the last good state: {err}")
            return False
        finally:
            done = self.sim.state.steps - first
            if done:
                self.step_times.add(time.perf_counter() - start, done)
        self.failing = False
        return True

    def _sample_done(self, period: float) -> None:
        """After a publish boundary: publish, then let the watchdog act for the next period."""
        out = self._outputs()
        self._last_outputs = out
        self._publish(out)
        if self.watchdog.update(self.sim, out.time, period):
            self.get_logger().warning(f"watchdog: no command for {self.watchdog.timeout:g} s at t = {out.time:.3f} s; "
                                      f"action {self.watchdog.action.value}")

    def _realtime_tick(self) -> None:
        if self.realtime is None:  # real time starts at the first tick, not at construction
            self.realtime = RealtimeClock(self.sim.dt, self.publish_period, self.sim.state.steps)
        rt, sim = self.realtime, self.sim
        now = time.perf_counter()
        if self.failing:  # retry one step per tick, republish the last good state (not recorded again)
            if not self._run_steps(1):
                self._publish(self._last_outputs, record=False)
                return
            rt.restart(sim.state.steps)  # recovered: do not sprint to make up the stalled time
        due = rt.due_step(now)
        deadline = now + BATCH_BUDGET_S
        while sim.state.steps < due:
            first = sim.state.steps
            to_boundary = self.decimation - first % self.decimation
            ok = self._run_steps(min(due - first, to_boundary))
            rt.finished(first, sim.state.steps, time.perf_counter())
            if sim.state.steps % self.decimation == 0 and sim.state.steps != first:
                self._sample_done(self.publish_period)
            if not ok or time.perf_counter() > deadline:
                break
        lag = rt.lag(sim.state.steps, time.perf_counter())
        if lag > LAG_WARN_S:
            self._warn_throttled("lag", f"{lag:.2f} s behind real time ({rt.late_steps} late steps so far); "
                                        "the rig is too slow for real time on this machine")

    def advance_period(self) -> bool:
        """Fast mode: one publish period of steps, then publish (False if the solver failed)."""
        if not self._run_steps(self.decimation):
            self._publish(self._last_outputs, record=False)
            return False
        self._sample_done(self.publish_period)
        return True

    def advance_control_periods(self, periods: int) -> tuple[bool, str]:
        """Lockstep: ``periods`` control periods, publishing after each."""
        for _ in range(max(1, periods)):
            if not self._run_steps(self.control_steps):
                self._publish(self._last_outputs, record=False)
                return False, self.last_error
            self._sample_done(self.control_steps * self.sim.dt)
        return True, f"advanced {max(1, periods)} control period(s)"

    # ------------------------------------------------------------------ callbacks

    def _on_command(self, valid: bool) -> None:
        if valid:
            self.watchdog.feed(self.now_s())
        if self.mode is st.Mode.LOCKSTEP and self._awaiting_command:
            self._awaiting_command = False
            self.advance_control_periods(1)

    def _config_changed(self, config: cfg.Config) -> None:
        text = cfg.dump(config)
        self._config_pub.publish(conv.string(text))
        if self.recorder is not None:
            self.recorder.write_config(text, self.now_s())
        if self.live is not None:
            self.live.publish_config(text, self.now_s())

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        before = self.now_s()
        self.sim.reset()
        self._offset = before + self.publish_period
        self.watchdog.rebase(0.0)
        self.failing = False
        if self.realtime is not None:
            self.realtime.restart(self.sim.state.steps)
        self._config_changed(self.sim.config)
        self._last_outputs = self._outputs()
        self._publish(self._last_outputs)
        response.success, response.message = True, f"reset to the initial state at node time {self.now_s():.6f} s"
        self.get_logger().info(response.message)
        return response

    def _on_step(self, request: Any, response: Any) -> Any:
        if self.mode is not st.Mode.LOCKSTEP:
            response.success, response.message = False, f"~/step works in lockstep mode only (mode is {self.mode.value})"
        else:
            response.success, response.message = self.advance_control_periods(int(request.periods))
        response.time = self.now_s()
        response.state = conv.drill_state(self._custom[0], self._last_outputs)
        return response

    def _publish_diagnostics(self) -> None:
        if self.recorder is not None:
            self.recorder.flush()  # an idle lockstep node writes nothing, so flush here too (kill -9)
        self.rate.sample(self.sim.time + self._offset)
        p50, p99, pmax = self.step_times.percentiles()
        rt = self.realtime
        health = diag.Health(
            mode=self.mode.value, sim_time=self.now_s(), rtf_window=self.rate.window,
            rtf_overall=self.rate.overall(self.now_s()), step_p50_ms=p50 * 1e3, step_p99_ms=p99 * 1e3,
            step_max_ms=pmax * 1e3, steps=self.step_times.total_steps,
            late_steps=rt.late_steps if rt else 0,
            lag_s=rt.lag(self.sim.state.steps, time.perf_counter()) if rt else math.nan,
            refactorisations=self.sim.state.refactorisations, substeps=self.sim.state.substeps,
            solver_errors=self.solver_errors, solver_failing=self.failing, last_error=self.last_error,
            commands_received=sum(self.inputs.received.values()), commands_refused=self.inputs.refused,
            last_refusal=self.inputs.last_refusal, parameter_rejections=self.parameters.rejected,
            watchdog=self.watchdog.state,
            recording=str(self.recorder.directory) if self.recorder else "off",
        )
        status = diag.status(self.get_fully_qualified_name(), health, LAG_WARN_S)
        self._diag_pub.publish(diag.array(self.get_clock().now().to_msg(), status))
        if self.recorder is not None or self.live is not None:  # the bag shows refusals, watchdog trips too
            level = int.from_bytes(status.level, "little") if isinstance(status.level, bytes) else int(status.level)
            record = (self.now_s(), status.name, level, status.message, {kv.key: kv.value for kv in status.values})
            if self.recorder is not None:
                self.recorder.write_diagnostics(*record)
            if self.live is not None:
                self.live.publish_diagnostics(*record)

    def health_summary(self) -> str:
        p50, p99, pmax = self.step_times.percentiles()
        rt = self.realtime
        late = f", late steps {rt.late_steps}" if rt else ""
        return (f"simulated {self.now_s():.3f} s, {self.step_times.total_steps} steps, {self.published} samples "
                f"published, step p50/p99/max {p50 * 1e3:.3f}/{p99 * 1e3:.3f}/{pmax * 1e3:.3f} ms{late}, "
                f"{self.solver_errors} solver errors, {self.inputs.refused} commands refused")

    def close(self) -> None:
        """Close the recording and the live server (idempotent); call before destroying the node."""
        if self.live is not None:
            self.live.stop()
        if self.recorder is not None:
            self.recorder.close()


def spin(node: SimNode, executor: SingleThreadedExecutor, stop: StopRequest) -> None:
    """Run the node until a stop signal or an external shutdown."""
    executor.add_node(node)
    if node.mode is st.Mode.FAST:
        while stop.signum is None and rclpy.ok():
            node.advance_period()
            executor.spin_once(timeout_sec=0)  # commands, services, the diagnostics timer
    else:
        while stop.signum is None and rclpy.ok():
            executor.spin_once(timeout_sec=0.05)


def main(args: list[str] | None = None) -> int:
    """Entry point ``sim_node``: ``sim_node --ros-args -p mode:=lockstep -p set:="['a.b=1']"``."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopRequest()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, stop)
    node: SimNode | None = None
    code = 0
    try:
        node = SimNode()
        executor = SingleThreadedExecutor()
        spin(node, executor, stop)
        if stop.signum is not None:
            node.get_logger().info(f"stopping on signal {stop.signum}")
    except (DrillSimError, BagError) as err:
        print(f"sim_node: error: {err}", file=sys.stderr)
        code = 2
    except KeyboardInterrupt:
        code = 130
    finally:
        if node is not None:
            node.close()
            node.get_logger().info(node.health_summary())
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
