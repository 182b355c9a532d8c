"""Realtime mode in sim_node's own loop (:func:`drill_sim.ros.sim_node.spin`), in this process.

Hostile: a callback that blocks the loop for half a second. The steps due meanwhile are
counted late, the node catches up instead of carrying the lag, commands keep being taken and
nothing crashes. Behaviour, not speed: the rig is the short one (far faster than real time
on any machine that runs the suite), and the checks leave seconds of slack.
"""

from __future__ import annotations

import time

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosharness import SHORT, free_domain
from std_msgs.msg import Float64

from drill_sim.ros import sim_node

pytestmark = pytest.mark.ros

STALL_S = 0.5


@pytest.mark.slow
def test_a_blocking_callback_is_caught_up_counted_and_commands_still_arrive() -> None:
    context = Context()
    rclpy.init(context=context, domain_id=free_domain())
    node = helper = None
    try:
        node = sim_node.SimNode(context=context, parameter_overrides=[
            Parameter("mode", value="realtime"), Parameter("record", value="none"), Parameter("set", value=SHORT)])
        helper = Node("test_commander", context=context)
        speed_cmd = helper.create_publisher(Float64, "top_drive/speed_cmd", 10)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(helper)  # its timers run in the node's loop, between batches, like any callback
        stall: dict[str, float] = {}

        def block() -> None:
            blocker.cancel()
            assert node is not None and node.realtime is not None
            stall["late_before"], stall["steps_before"] = node.realtime.late_steps, node.sim.state.steps
            time.sleep(STALL_S)
            stall["end"] = time.perf_counter()

        blocker = helper.create_timer(1.0, block)
        helper.create_timer(0.1, lambda: speed_cmd.publish(Float64(data=5.0)))
        deadline = time.monotonic() + 4.0
        sim_node.spin(node, executor, lambda: time.monotonic() > deadline)

        rt = node.realtime
        assert rt is not None and "end" in stall, "the blocking callback never ran"
        steps = node.sim.state.steps
        due_in_stall = STALL_S / node.sim.dt
        assert rt.late_steps - stall["late_before"] >= 0.8 * due_in_stall  # the stalled steps are counted late
        lag = rt.lag(steps, time.perf_counter())
        assert lag < sim_node.LAG_WARN_S, f"{lag:.2f} s behind real time 2.5 s after the stall"  # caught up
        assert steps * node.sim.dt > 3.0  # the stalled time was made up, not dropped
        assert node.published == steps // node.decimation + 1  # every sample out, plus the one at t = 0
        assert node.inputs.received["top_drive/speed_cmd"] > 10 and node.sim.commands().speed == 5.0
        assert not node.failing and node.inputs.refused == 0
    finally:
        if helper is not None:
            helper.destroy_node()
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.shutdown(context=context)


@pytest.mark.slow
def test_bench_companions_that_fail_are_named_in_one_line_and_all_stopped(tmp_path) -> None:
    """``bench --node``'s child processes: a controller that cannot start is an error, and nothing is left running."""
    from drill_sim.errors import DrillSimError
    from drill_sim.ros.bench import _Companions

    companions = _Companions(tmp_path, free_domain(), str(tmp_path / "missing.yaml"))
    try:
        deadline = time.monotonic() + 60.0
        with pytest.raises(DrillSimError) as err:
            while time.monotonic() < deadline:
                companions.check_alive()
                time.sleep(0.1)
        message = str(err.value)
        assert "stiff_pi exited with code 2" in message and "missing.yaml" in message and "\n" not in message
    finally:
        codes = companions.stop()
    assert codes["stiff_pi"] == 2 and codes["echo"] is not None  # the echo stopped on SIGINT, not killed
    assert all(proc.poll() is not None for proc in companions.procs.values())
    companions.stop()  # again: harmless


class _FakeInputs:
    def __init__(self) -> None:
        self.takes = 0

    def take_queued(self) -> int:
        self.takes += 1
        return 0


class _FakeExecutor:
    """Counts executor turns; ``wait_for_ready_callbacks`` finds nothing ready, as rclpy's would."""

    def __init__(self) -> None:
        self.turns: list[float] = []
        self.spins: list[float] = []

    def wait_for_ready_callbacks(self, timeout_sec: float) -> None:
        from rclpy.executors import TimeoutException

        self.turns.append(timeout_sec)
        raise TimeoutException()

    def spin_once(self, timeout_sec: float) -> None:
        self.spins.append(timeout_sec)


def test_callbacks_give_the_executor_one_turn_per_service_period_and_take_commands_before_batches() -> None:
    """Hostile timing: 1000 serves within one service period cost one executor turn; commands are taken on demand."""
    clock = [100.0]
    node, executor = type("FakeNode", (), {"inputs": _FakeInputs()})(), _FakeExecutor()
    callbacks = sim_node.Callbacks(node, executor, now=lambda: clock[0])  # type: ignore[arg-type]
    for _ in range(1000):
        callbacks.serve()
        clock[0] += 0.5 * sim_node.SERVICE_PERIOD_S / 1000
    assert len(executor.turns) == 1 and node.inputs.takes == 0
    clock[0] += sim_node.SERVICE_PERIOD_S
    callbacks.serve()
    assert len(executor.turns) == 2  # the next period: a turn again
    callbacks.commands()
    assert node.inputs.takes == 1

    # waiting: a due turn waits in the executor (a service call would wake it), capped at the stop poll
    clock[0] += sim_node.SERVICE_PERIOD_S
    callbacks.wait(10.0)
    assert executor.spins == [sim_node.STOP_POLL_S]
    started = time.perf_counter()
    callbacks.wait(0.003)  # no turn due: a plain sleep of what was asked
    assert executor.spins == [sim_node.STOP_POLL_S] and time.perf_counter() - started >= 0.003
    callbacks.wait(-1.0)  # past due: returns at once
    clock[0] += sim_node.SERVICE_PERIOD_S
    callbacks.wait(-1.0)  # past due with a turn due: a turn that does not block
    assert executor.spins == [sim_node.STOP_POLL_S, 0.0]


def test_the_node_loop_under_sched_fifo_is_restored_afterwards() -> None:
    """Where the machine allows SCHED_FIFO (root in CI), the loop gets it and gives it back."""
    import logging
    import os

    if not hasattr(os, "sched_setscheduler"):
        pytest.skip("no SCHED_FIFO on this platform")
    before = (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority)
    logger = logging.getLogger("test_realtime_priority")
    logger.setLevel(logging.INFO)
    warnings: list[str] = []
    handler = logging.Handler()
    handler.emit = lambda record: warnings.append(record.getMessage())  # type: ignore[method-assign]
    logger.addHandler(handler)
    try:
        with sim_node.realtime_priority(10, logger):
            inside = os.sched_getscheduler(0)
    finally:
        logger.removeHandler(handler)
    assert (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority) == before
    if inside == os.SCHED_FIFO:
        assert warnings == ["pacing loop under SCHED_FIFO priority 10"]
    else:  # not permitted here: unchanged, and one warning that says how to permit it
        assert inside == before[0] and len(warnings) == 1 and "rtprio" in warnings[0], warnings
    with sim_node.realtime_priority(0, logger):
        assert os.sched_getscheduler(0) == before[0]
