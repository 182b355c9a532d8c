"""Start at once: the realtime clock of sim_node starts only when the first step is ready.

numba compiles a kernel on its first call (half a minute after an install). The node warms the
kernels up in its constructor, before any timer exists, so that time never counts as the rig
falling behind real time. Here compilation is modelled by a wait of ``COMPILE_S`` at the first
kernel use of the process, whichever comes first, the warm-up or a step: started before the
warm-up, the realtime clock would be ``COMPILE_S`` behind at once.
"""

from __future__ import annotations

import time

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosharness import SHORT, free_domain

from drill_sim.ros import sim_node
from drill_sim.stepping.simulator import Simulator

COMPILE_S = 2.0


class _FirstUse:
    """numba's compile-on-first-use, shortened: the first kernel call of the process waits COMPILE_S."""

    def __init__(self) -> None:
        self.ready_at: float | None = None

    def wait(self) -> None:
        if self.ready_at is None:
            time.sleep(COMPILE_S)
            self.ready_at = time.perf_counter()


@pytest.mark.ros
def test_the_realtime_clock_starts_after_the_kernels_are_ready(monkeypatch: pytest.MonkeyPatch) -> None:
    first = _FirstUse()
    warm_up, advance = sim_node.warm_up, Simulator.advance

    def compiling_warm_up(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202 - the wrapped signature
        first.wait()
        return warm_up(*args, **kwargs)

    def compiling_advance(self, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003, ANN202
        first.wait()
        return advance(self, *args, **kwargs)

    monkeypatch.setattr(sim_node, "warm_up", compiling_warm_up)
    monkeypatch.setattr(Simulator, "advance", compiling_advance)
    context = Context()
    rclpy.init(context=context, domain_id=free_domain())
    node = None
    try:
        node = sim_node.SimNode(context=context, parameter_overrides=[
            Parameter("mode", value="realtime"), Parameter("record", value="none"), Parameter("set", value=SHORT)])
        executor = SingleThreadedExecutor(context=context)
        deadline = time.monotonic() + 1.5
        sim_node.spin(node, executor, lambda: time.monotonic() > deadline)  # sim_node's own loop
        clock = node.realtime
        assert clock is not None and first.ready_at is not None
        assert clock.wall_start >= first.ready_at  # real time starts once the kernels are ready
        steps = node.sim.state.steps
        assert steps * node.sim.dt > 1.0  # it kept up with the wall clock from the start
        lag = clock.lag(steps, time.perf_counter())
        assert lag < sim_node.LAG_WARN_S, f"{lag:.2f} s behind real time"
        assert clock.late_steps < 0.1 * COMPILE_S / node.sim.dt, clock.late_steps
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.shutdown(context=context)
