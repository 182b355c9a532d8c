"""``sim_node``: the drillstring simulator as a ROS 2 node.

A thin adapter over :class:`~drill_sim.stepping.simulator.Simulator`: it turns command
topics into ``set_*_command`` calls, time into ``step()`` calls, ``outputs()`` into
messages, ROS parameters into ``retune()``; it does no physics of its own. All topic names
are relative (``--ros-args -r __ns:=/rig1`` moves a whole rig). The node has its own clock,
*node time* = simulated time, kept monotonic across ``~/reset`` (a reset restarts the rig one
publish period later on the same clock, so stamps, ``/clock`` and the bag never go back).

Modes (parameter ``mode``):

* ``realtime``: the spin loop paces the physics to the wall clock
  (:class:`~drill_sim.stepping.timing.RealtimePacer`): it sleeps (or gives the executor its
  turn, :class:`Callbacks`) until the next batch of steps is due (a batch ends at the next
  publish boundary or after a quarter of a publish period of steps), takes the queued
  commands, runs the batch, publishes the sample the moment its step is done, and never runs
  ahead of real time. Behind the wall clock (a stall, a blocking callback) it runs batches
  back to back, letting callbacks in every :data:`BATCH_BUDGET_S`, until it has caught up.
  Late steps (finished more than one publish period after their own wall deadline) are
  counted and the lag is reported and warned about, never hidden. Parameter
  ``realtime_priority`` (1..99) runs the loop's thread under SCHED_FIFO
  (:func:`realtime_priority`).
* ``fast``: steps as fast as it can, one publish period at a time, publishing ``/clock`` and
  every topic, taking the queued commands in between and giving the executor a turn
  (services, parameters, timers) every :data:`SERVICE_PERIOD_S` of wall time (:class:`Callbacks`).
* ``lockstep``: advances one control period only when asked: on ``~/step`` (``periods``
  control periods), or when a command (valid or refused) arrives after the latest published
  state, so a controller answering each state with one command gets identical results on
  every run. ``/clock`` is published after each advance. One ``~/step`` may ask for at most
  :data:`MAX_STEP_S` simulated seconds (more is refused, the reply says how many periods fit);
  while it runs, diagnostics keep coming and a stop signal ends it after the current period.

Recording (parameter ``record``): a rosbag2/MCAP bag via
:class:`~drill_sim.io.recorder.BagRecorder`: every command as received (refused ones
included, stamped with the node time at receipt), every published sample, and the resolved
config on ``drill_sim/config`` at t = 0, after every accepted parameter change and after
every reset (each message is the whole config then in force). The path is checked before the
simulator is built (an unwritable one stops the node at start with one line). If a write fails
later (disk full) the node logs one error line, diagnostics go to ERROR with the reason, the
bag is left readable up to its last flushed chunk, and the rig keeps running unrecorded.

Live view (parameter ``foxglove_port``, off by default): a Foxglove WebSocket server in the
node's process (:mod:`drill_sim.ros.live`), so Foxglove shows the rig with no ROS install on
its side; clients' commands, service calls and parameter updates take the ROS paths.

Stopping: SIGINT and SIGTERM only set a flag (rclpy's own handlers are not installed, so no
exception can land in the middle of a bag write); the spin loop sees it within 50 ms, the
bag is closed with its index and ``metadata.yaml``. A second signal aborts at once. Physics
runs in :meth:`Simulator.advance` batches of ~50 ms of wall time with the flag checked between
them, so a long publish period, control period or ``~/step`` on any mesh and time step still
stops within a second.
"""

from __future__ import annotations

import contextlib
import gc
import math
import os
import signal
import sys
import time
from dataclasses import replace
from collections.abc import Callable, Iterator
from typing import Any

import rclpy
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.exceptions import ParameterException
from rclpy.executors import ConditionReachedException, ShutdownException, SingleThreadedExecutor, TimeoutException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from diagnostic_msgs.msg import DiagnosticArray
from drill_sim_msgs.srv import Step
from std_msgs.msg import String
from std_srvs.srv import Trigger

from drill_sim import config as cfg
from drill_sim.errors import DrillSimError, SolverError
from drill_sim.io import topics as t
from drill_sim.io.messages import clock_cdr, seconds_to_ns, serialize_outputs
from drill_sim.io.recorder import BagRecorder
from drill_sim.ros import conversions as conv
from drill_sim.ros import diagnostics as diag
from drill_sim.ros import live
from drill_sim.ros import settings as st
from drill_sim.ros.commands import CommandInputs
from drill_sim.ros.runtime_params import RuntimeParameters, declare_start_values
from drill_sim.outputs import Outputs
from drill_sim.shutdown import stop_on_signals
from drill_sim.stepping.simulator import Simulator
from drill_sim.stepping.timing import RateMeter, RealtimeClock, RealtimePacer, StepTimes, use_realtime_priority
from drill_sim.stepping.warmup import warm_up
from drill_sim.stepping.watchdog import Watchdog

NODE_NAME = "sim_node"
DIAGNOSTICS_PERIOD_S = 1.0  # wall clock
LAG_WARN_S = 0.25  # realtime: warn when this far behind the wall clock
BATCH_BUDGET_S = 0.05  # realtime: longest catch-up batch before callbacks get a turn
MAX_WAIT_PERIODS = 0.25  # realtime: longest a due step waits for its batch, in publish periods
STOP_POLL_S = 0.05  # realtime and lockstep: longest wait before the stop flag is looked at again
LOG_THROTTLE_S = 5.0
MAX_STEP_S = 60.0  # simulated seconds one ~/step may ask for
DRAIN_BUDGET_S = 0.02  # fast and realtime: longest one executor turn runs callbacks [s of wall time]
LISTENERS_PERIOD_S = 0.05  # wall seconds between two looks at which output topics have subscribers
SERVICE_PERIOD_S = 0.05  # fast and realtime: wall seconds between two executor turns (services, parameters, timers)


class SimNode(Node):
    """The simulated rig on ROS. Construct after ``rclpy.init``; call :meth:`close` when done."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.settings = st.declare(self)
        self.should_stop: Callable[[], bool] = lambda: False  # set by spin(): a stop signal arrived
        self._stopped = False  # a batch was cut short by should_stop
        self.recorder = self._make_recorder()  # an unwritable path fails here, before the statics
        config = declare_start_values(self, st.load_config(self.settings))
        ready = warm_up(on_compile=self.get_logger().info)  # compiled before any clock starts (realtime: at the first tick)
        if ready.compiled:
            self.get_logger().info(ready.describe())
        self.sim = Simulator(config)
        dt = self.sim.dt
        rate = self.settings.publish_rate or config.output.rate
        self.decimation = max(1, int(round(1.0 / (rate * dt))))
        self.publish_period = self.decimation * dt
        control = self.settings.control_period or self.publish_period
        self.control_steps = max(1, int(round(control / dt)))
        self.mode = self.settings.mode
        self._offset = 0.0  # node time = offset + simulated time
        # Foxglove without ROS; started before the bag is opened, so a port in use leaves no bag
        # (at most the empty directory of the recording-path check above)
        self.live = live.start(self) if self.settings.foxglove_port else None
        try:
            self._open_recorder(config)
        except BaseException:
            if self.live is not None:  # the node will not exist to close it
                self.live.stop()
            raise
        self.step_times = StepTimes()
        self.rate = RateMeter(0.0)
        self.realtime: RealtimeClock | None = None
        self.watchdog = Watchdog(self.settings.watchdog_timeout, self.settings.watchdog_action,
                                 self.settings.watchdog_ramp_rate)
        self.solver_errors, self.last_error, self.failing = 0, "", False
        self.published = 0
        self._awaiting_command = False  # lockstep: a state is out, the next command advances
        self._last_warn: dict[str, float] = {}
        self._last_diagnostics = time.monotonic()
        self._recent = {name: diag.Recent() for name in ("late", "refused", "lost")}
        self._last_outputs = self._outputs()
        self._create_publishers()
        self.inputs = CommandInputs(self, lambda: self.sim, self.now_s, self.recorder, self._on_command)
        self.parameters = RuntimeParameters(self, self.sim, self._config_changed)
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(Step, "~/step", self._on_step)
        self.create_timer(DIAGNOSTICS_PERIOD_S, self._publish_diagnostics)
        self._publish(self._last_outputs)  # the initial state, t = 0
        self.get_logger().info(
            f"{self.mode.value} mode, dt {dt * 1e3:g} ms, publishing every {self.publish_period * 1e3:g} ms"
            + (f", control period {self.control_steps * dt * 1e3:g} ms" if self.mode is st.Mode.LOCKSTEP else "")
            + f", {self.sim.model.n_nodes} nodes, recording to "
            + (str(self.recorder.directory) if self.recorder else "nothing")
            + (f", live view at {self.live.url} (Foxglove WebSocket)" if self.live else ""))

    # ------------------------------------------------------------------ set-up

    def _make_recorder(self) -> BagRecorder | None:
        if self.settings.record is None:
            return None
        recorder = BagRecorder(self.settings.record, namespace=self.get_namespace(), on_failure=self._recording_failed)
        recorder.preflight()
        return recorder

    def _open_recorder(self, config: cfg.Config) -> None:
        if self.recorder is not None:
            self.recorder.open()
            self.recorder.write_config(cfg.dump(config), 0.0)

    def _recording_failed(self, message: str) -> None:
        self.get_logger().error(f"{message}; the rig keeps running unrecorded")

    def _publisher(self, msg_type: Any, name: str, qos: Any) -> Any:
        # No QoS event handlers on the node's own publishers: each is a waitable that every
        # executor wait adds to its wait set (the node's 22 of them cost ~0.5 ms of CPU per wait,
        # two thirds of it), and a subscriber asking for incompatible QoS is warned about on its
        # own side by its subscription's default handler. The command subscriptions keep theirs.
        return self.create_publisher(msg_type, name, qos,
                                     event_callbacks=PublisherEventCallbacks(use_default_callbacks=False))

    def _create_publishers(self) -> None:
        # QoS from drill_sim.io.topics: the same profile the recorder writes as offered QoS
        self._output_pubs = {topic.name: self._publisher(conv.MESSAGE_CLASSES[topic.msgtype], topic.name, conv.qos(topic))
                             for topic in t.OUTPUT_TOPICS}
        self._state_pub = self._output_pubs[t.DRILL_STATE_TOPIC.name]
        self._listened: frozenset[str] = frozenset()
        self._listeners_due = -math.inf
        assert [topic.name for topic in t.OUTPUT_TOPICS if topic.latched] == [t.DRILL_STATE_TOPIC.name]  # _publish may skip the others
        out = conv.qos(t.DIAGNOSTICS)
        self._diag_pub = self._publisher(DiagnosticArray, t.DIAGNOSTICS.name, out)
        self._config_pub = self._publisher(String, t.CONFIG.name, conv.qos(t.CONFIG))
        self._config_pub.publish(conv.string(cfg.dump(self.sim.config)))
        self._clock_pub = (self._publisher(Clock, "/clock", out)
                           if self.mode in (st.Mode.FAST, st.Mode.LOCKSTEP) else None)

    # ------------------------------------------------------------------ time and publishing

    def now_s(self) -> float:
        """Node time [s]: simulated time, monotonic across resets."""
        return self._offset + self.sim.time

    def _outputs(self) -> Outputs:
        out = self.sim.outputs()
        return replace(out, time=out.time + self._offset) if self._offset else out

    def _publish(self, out: Outputs, record: bool = True) -> None:
        """One sample on every output topic (and into the bag).

        The messages are CDR bytes from :func:`~drill_sim.io.messages.serialize_outputs`, the
        recorder's own encoder (``struct``, about 15 µs for the whole sample), published raw
        and written to the bag as they are: no rclpy message objects are built (about 110 µs a
        sample, plus a conversion in every ``publish``). A volatile topic nobody subscribes to
        is not published at all (recorded all the same): it would reach no one, and a later
        subscriber of a volatile topic gets only later samples anyway. Who subscribes is looked
        up every :data:`LISTENERS_PERIOD_S` of wall time, not per sample. The latched
        ``drill/state`` always goes out, for a controller that joins later.
        """
        if self._clock_pub is not None:
            self._clock_pub.publish(clock_cdr(out.time))
        encoded = serialize_outputs(out)  # the bag's own CDR encoder: one encoding for the wire and the bag
        listened = self._listened_topics()
        for name, data in encoded:
            if name in listened:
                self._output_pubs[name].publish(data)
        if record and self.recorder is not None:
            self.recorder.write_serialized(seconds_to_ns(out.time), encoded)
        if self.live is not None:  # nobody connected: one test, nothing serialised
            self.live.publish(out)
        self.published += 1
        self._awaiting_command = True

    def _listened_topics(self) -> frozenset[str]:
        """The output topics to publish: ``drill/state`` and every one with a subscriber (refreshed in turns)."""
        now = time.monotonic()
        if now >= self._listeners_due:
            self._listeners_due = now + LISTENERS_PERIOD_S
            self._listened = frozenset(name for name, publisher in self._output_pubs.items()
                                       if publisher is self._state_pub or publisher.get_subscription_count())
        return self._listened

    def _warn_throttled(self, key: str, text: str) -> None:
        now = time.monotonic()
        if now - self._last_warn.get(key, -math.inf) >= LOG_THROTTLE_S:
            self._last_warn[key] = now
            self.get_logger().warning(text)

    # ------------------------------------------------------------------ stepping

    def _run_steps(self, count: int) -> bool:
        """``count`` physics steps, timed, with diagnostics and the stop flag seen between batches.

        :meth:`Simulator.advance` runs in numba batches of ~50 ms of wall time and asks between
        them whether to stop; the node publishes due diagnostics there too, so a long publish
        period, control period or ``~/step`` on any mesh and time step still stops within a
        second and stays visible. On a :class:`SolverError` the simulator keeps its last good
        state and False is returned; the error goes to the log and diagnostics. A stop ends the
        batch early: ``_stopped`` is set and True returned (callers then publish nothing for the
        unfinished period).
        """
        def between_batches() -> bool:
            self._diagnostics_if_due()
            return self.should_stop()

        first, start = self.sim.state.steps, time.perf_counter()
        try:
            finished = self.sim.advance(count * self.sim.dt, stop=between_batches)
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
        if not finished:
            self._stopped = True
            return True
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

    def _retry_failed_step(self) -> None:
        """Realtime, after a solver error: one step; on success real time restarts from here."""
        first = self.sim.state.steps
        if not self._run_steps(1):
            self._publish(self._last_outputs, record=False)  # the last good state again, not recorded again
            return
        if self.realtime is not None:
            self.realtime.restart(self.sim.state.steps)  # recovered: do not sprint to make up the stalled time
        if self.sim.state.steps % self.decimation == 0 and self.sim.state.steps != first:
            self._sample_done(self.publish_period)

    def _warn_if_lagging(self) -> None:
        rt = self.realtime
        if rt is None:
            return
        lag = rt.lag(self.sim.state.steps, time.perf_counter())
        if lag > LAG_WARN_S:
            self._warn_throttled("lag", f"{lag:.2f} s behind real time ({rt.late_steps} late steps so far); "
                                        "the rig is too slow for real time on this machine")

    def advance_period(self) -> bool:
        """Fast mode: one publish period of steps, then publish (False if the solver failed)."""
        if not self._run_steps(self.decimation):
            self._publish(self._last_outputs, record=False)
            return False
        if self._stopped:
            return False
        self._sample_done(self.publish_period)
        return True

    def advance_control_periods(self, periods: int) -> tuple[bool, str]:
        """Lockstep: ``periods`` control periods (0 means 1), publishing after each.

        More than :data:`MAX_STEP_S` simulated seconds in one call is refused (the reply says
        how many periods fit); a stop signal ends the call after the period in progress.
        """
        periods = max(1, int(periods))
        period_s = self.control_steps * self.sim.dt
        most = max(1, int(MAX_STEP_S / period_s + 1e-9))
        if periods > most:
            return False, (f"periods {periods} asks for {periods * period_s:.6g} s of simulated time; at most "
                           f"{MAX_STEP_S:g} s ({most} periods of {period_s:g} s) per call, call again for more")
        for done in range(periods):
            if self.should_stop():
                return False, f"stopping on a signal after {done} of {periods} period(s)"
            if not self._run_steps(self.control_steps):
                self._publish(self._last_outputs, record=False)
                return False, self.last_error
            if self._stopped:
                return False, f"stopping on a signal after {done} of {periods} period(s)"
            self._sample_done(period_s)
            self._diagnostics_if_due()
        return True, f"advanced {periods} control period(s)"

    # ------------------------------------------------------------------ callbacks

    def _on_command(self, valid: bool) -> None:
        self.watchdog.arm(self.now_s())  # a controller sending only NaN trips it too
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
        try:
            self.sim.reset()  # a mud change re-solves the statics, which may fail: the rig then runs on
        except Exception as err:  # noqa: BLE001 - a service callback must answer, not kill the node
            response.success, response.message = False, f"reset refused, the rig runs on: {type(err).__name__}: {err}"
            self.get_logger().warning(response.message)
            return response
        self._offset = before + self.publish_period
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
        response.state = conv.drill_state(self._last_outputs)
        return response

    def _diagnostics_if_due(self) -> None:
        """Inside a long batch or ~/step, where the diagnostics timer cannot fire."""
        if time.monotonic() - self._last_diagnostics >= DIAGNOSTICS_PERIOD_S:
            self._publish_diagnostics()

    def _publish_diagnostics(self) -> None:
        self._last_diagnostics = time.monotonic()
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
            recording=(("stopped: " if self.recorder.failure else "") + str(self.recorder.directory)
                       if self.recorder else "off"),
            recording_error=self.recorder.failure or "" if self.recorder else "",
            commands_lost=self.inputs.lost, commands_lost_dds=self.inputs.lost_dds,
            recent_late_steps=self._recent["late"].update(rt.late_steps if rt else 0),
            recent_refused=self._recent["refused"].update(self.inputs.refused),
            recent_lost=self._recent["lost"].update(self.inputs.lost + self.inputs.lost_dds),
            live_view=self.live.url if self.live is not None else "off",
            live_refused=self.live.refused if self.live is not None else 0,
        )
        status = diag.status(self.get_fully_qualified_name(), health, LAG_WARN_S)
        self._diag_pub.publish(diag.array(self.get_clock().now().to_msg(), status))
        if (self.recorder is not None and not self.recorder.failure) or self.live is not None:
            # the bag and the live view show refusals, watchdog trips and solver trouble too
            level = int.from_bytes(status.level, "little") if isinstance(status.level, bytes) else int(status.level)
            record = (self.now_s(), status.name, level, status.message, {kv.key: kv.value for kv in status.values})
            if self.recorder is not None and not self.recorder.failure:
                self.recorder.write_diagnostics(*record)
            if self.live is not None:
                self.live.publish_diagnostics(*record)

    def health_summary(self) -> str:
        p50, p99, pmax = self.step_times.percentiles()
        rt = self.realtime
        late = f", late steps {rt.late_steps}" if rt else ""
        return (f"simulated {self.now_s():.3f} s, {self.step_times.total_steps} steps, {self.published} samples "
                f"published, step p50/p99/max {p50 * 1e3:.3f}/{p99 * 1e3:.3f}/{pmax * 1e3:.3f} ms{late}, "
                f"{self.solver_errors} solver errors, {self.inputs.refused} commands refused, "
                f"{self.inputs.lost + self.inputs.lost_dds} lost")

    def close(self) -> None:
        """Close the recording and the live server (idempotent); call before destroying the node."""
        if self.live is not None:
            self.live.stop()
        if self.recorder is not None:
            self.recorder.close()


def run_ready_callbacks(executor: SingleThreadedExecutor, budget_s: float = DRAIN_BUDGET_S) -> int:
    """Run every callback that is ready now (for at most ``budget_s``); returns how many ran.

    ``spin_once(0)`` runs one and costs a wait-set rebuild (~1 ms here) each time; one wait
    here yields all that is ready, so commands, services and timers all get their turn between
    two fast-mode periods.
    """
    deadline = time.monotonic() + budget_s
    ran = 0
    while time.monotonic() < deadline:
        try:
            handler, _, _ = executor.wait_for_ready_callbacks(timeout_sec=0)
        except (TimeoutException, ShutdownException, ConditionReachedException):
            break
        handler()
        error = handler.exception()
        if error is not None:
            raise error
        ran += 1
    return ran


class Callbacks:
    """What the fast and realtime loops serve between batches: commands before each batch, the rest in turns.

    Commands are taken straight from their subscriptions (:meth:`CommandInputs.take_queued`, a
    few microseconds per topic) right before every batch (:meth:`commands`), so each batch
    starts from every command that has arrived, as when the executor ran them. Everything else
    (services, parameters, the diagnostics timer, QoS events) waits for an executor turn, at
    most every :data:`SERVICE_PERIOD_S` of wall time: one wait of rclpy's executor rebuilds its
    wait set in Python, about 1 ms of CPU here, and one per publish period was a third of the
    fast node's time and most of the realtime loop's. A service call or parameter change is
    therefore answered within about 50 ms of wall time plus one batch.
    """

    def __init__(self, node: SimNode, executor: SingleThreadedExecutor,
                 now: Callable[[], float] = time.monotonic) -> None:
        self.node, self.executor, self.now = node, executor, now
        self._next_turn = -math.inf

    def commands(self) -> None:
        """Every command queued now (call right before a batch)."""
        self.node.inputs.take_queued()

    def turn_due(self) -> bool:
        return self.now() >= self._next_turn

    def _turn_taken(self) -> None:
        self._next_turn = self.now() + SERVICE_PERIOD_S

    def serve(self) -> None:
        """An executor turn if one is due (never blocks)."""
        if self.turn_due():
            self._turn_taken()
            run_ready_callbacks(self.executor)

    def wait(self, seconds: float) -> None:
        """Up to ``seconds`` (at most :data:`STOP_POLL_S`): an executor turn if one is due, else a sleep.

        A due turn waits in the executor, so a service call arriving meanwhile is answered at
        once; otherwise the thread sleeps, costing nothing. Commands arriving meanwhile are
        taken by the next batch's :meth:`commands`.
        """
        seconds = min(seconds, STOP_POLL_S)
        if self.turn_due():
            self._turn_taken()
            self.executor.spin_once(timeout_sec=max(seconds, 0.0))
        elif seconds > 0:
            time.sleep(seconds)


class _RealtimeRig:
    """The node as :class:`~drill_sim.stepping.timing.RealtimePacer` drives it, with its callbacks."""

    def __init__(self, node: SimNode, callbacks: Callbacks) -> None:
        self.node, self.callbacks = node, callbacks

    @property
    def steps(self) -> int:
        return self.node.sim.state.steps

    def run(self, count: int) -> bool:
        node = self.node
        self.callbacks.commands()
        first = node.sim.state.steps
        ok = node._run_steps(count)
        if node._stopped:
            return False
        if node.sim.state.steps % node.decimation == 0 and node.sim.state.steps != first:
            node._sample_done(node.publish_period)
            node._warn_if_lagging()
        return ok

    def wait(self, seconds: float) -> None:
        self.callbacks.wait(seconds)

    def serve(self) -> None:
        self.callbacks.serve()


@contextlib.contextmanager
def realtime_priority(priority: int, logger: Any) -> Iterator[None]:
    """The calling thread under SCHED_FIFO at ``priority`` (0: unchanged) while inside; its policy restored after.

    Refused (no permission): one warning, and the loop paces under the default scheduler.
    """
    if not priority:
        yield
        return
    before = (os.sched_getscheduler(0), os.sched_getparam(0)) if hasattr(os, "sched_getscheduler") else None
    refused = use_realtime_priority(priority)  # says so where the platform has no SCHED_FIFO
    if refused:
        logger.warning(f"realtime_priority: {refused}; pacing under the default scheduler")
        yield
        return
    logger.info(f"pacing loop under SCHED_FIFO priority {priority}")
    try:
        yield
    finally:
        if before is not None:
            os.sched_setscheduler(0, *before)


def spin(node: SimNode, executor: SingleThreadedExecutor, should_stop: Callable[[], bool]) -> None:
    """Run the node until ``should_stop()`` (a stop signal) or an external shutdown.

    The executor is served from this loop in every mode (callbacks never run during a batch).
    Realtime mode starts its clock here, once the kernels are compiled and the node is built.
    """
    node.should_stop = should_stop
    executor.add_node(node)
    context = executor.context
    callbacks = Callbacks(node, executor)
    gc.freeze()  # what start-up built is never collected: a full collection then scans only what the loop makes
    if node.mode is st.Mode.FAST:
        while not should_stop() and context.ok():
            callbacks.commands()
            node.advance_period()
            callbacks.serve()
    elif node.mode is st.Mode.REALTIME:
        with realtime_priority(node.settings.realtime_priority, node.get_logger()):
            _pace(node, callbacks, lambda: should_stop() or not context.ok())
    else:
        while not should_stop() and context.ok():
            executor.spin_once(timeout_sec=STOP_POLL_S)


def _pace(node: SimNode, callbacks: Callbacks, done: Callable[[], bool]) -> None:
    """Realtime mode's loop (see :func:`spin`): the clock starts here, at the first batch."""
    node.realtime = RealtimeClock(node.sim.dt, node.publish_period, node.sim.state.steps)
    pacer = RealtimePacer(node.realtime, node.decimation, MAX_WAIT_PERIODS * node.publish_period, BATCH_BUDGET_S)
    rig = _RealtimeRig(node, callbacks)
    while not done():
        if node.failing:  # retry one step per wake-up
            node._retry_failed_step()
            if node.failing:
                rig.wait(node.publish_period)
        else:
            pacer.cycle(rig)


def main(args: list[str] | None = None) -> int:
    """Entry point ``sim_node``: ``sim_node --ros-args -p mode:=lockstep -p set:="['a.b=1']"``."""
    if hasattr(signal, "SIGXFSZ"):  # a file-size limit then fails a write like a full disk (handled)
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    with stop_on_signals() as stop:  # before rclpy starts: a signal during start-up stops cleanly too
        try:
            rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        except Exception as err:  # noqa: BLE001 - bad --ros-args: one line, not a traceback
            print(f"sim_node: error: cannot start ROS: {' '.join(str(err).split())}", file=sys.stderr)
            return 2
        node: SimNode | None = None
        code = 0
        try:
            node = SimNode()
            spin(node, SingleThreadedExecutor(), lambda: stop.requested)
            if stop.requested:
                node.get_logger().info(f"stopping on signal {stop.signum}")
        except DrillSimError as err:
            print(f"sim_node: error: {err}", file=sys.stderr)
            code = 2
        except ParameterException as err:  # a parameter rclpy itself refuses (e.g. a malformed name)
            print(f"sim_node: error: {' '.join(str(err).split())}", file=sys.stderr)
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
