"""Wall-clock bookkeeping and pacing for the node: step-time percentiles, late steps, real-time factor.

Kept apart from the node so that the benchmark reports exactly what ``diagnostics`` reports,
and so that the pacing of ``realtime`` mode (:class:`RealtimePacer`) can be tested on a fake
clock. A step is *late* when it finishes more than one publish period after its own wall
deadline, the wall time at which real time reached it (start + k·Δt): its sample then
reaches subscribers noticeably late.
"""

from __future__ import annotations

import math
import os
import time
from collections import deque
from collections.abc import Callable
from typing import Protocol

import numpy as np


class StepTimes:
    """Ring buffer of the last ``size`` step durations [s]."""

    def __init__(self, size: int = 10_000) -> None:
        self._times: deque[float] = deque(maxlen=size)
        self.total_steps = 0

    def add(self, seconds: float, steps: int = 1) -> None:
        """``steps`` steps that took ``seconds`` together (one batch: each gets the mean)."""
        self._times.extend([seconds / steps] * steps)
        self.total_steps += steps

    def percentiles(self, qs: tuple[float, ...] = (50, 99, 100)) -> tuple[float, ...]:
        if not self._times:
            return tuple(float("nan") for _ in qs)
        return tuple(float(v) for v in np.percentile(np.fromiter(self._times, float), qs))


class RealtimeClock:
    """Maps simulator steps to wall-clock deadlines (realtime mode)."""

    def __init__(self, dt: float, late_after: float, start_step: int = 0) -> None:
        self.dt = dt
        self.late_after = late_after
        self.wall_start = time.perf_counter()
        self.start_step = start_step
        self.late_steps = 0

    def restart(self, step: int) -> None:
        self.wall_start = time.perf_counter()
        self.start_step = step

    def deadline(self, step: int) -> float:
        """The wall time at which real time reaches step ``step``."""
        return self.wall_start + (step - self.start_step) * self.dt

    def due_step(self, now: float) -> int:
        """The step index real time has reached at wall time ``now``."""
        return self.start_step + int((now - self.wall_start) / self.dt)

    def lag(self, step: int, now: float) -> float:
        """Seconds the simulation is behind the wall clock (negative: ahead)."""
        return now - (self.wall_start + (step - self.start_step) * self.dt)

    def finished(self, first: int, last: int, now: float) -> None:
        """Steps ``first+1 .. last`` were completed at wall time ``now``; count the late ones."""
        # step k is late if now - deadline(k) > late_after; deadlines rise with k, so the late steps
        # are first+1 .. m. The division gives m to within rounding; the definition settles the edge.
        m = min(last, math.ceil(self.start_step + (now - self.wall_start - self.late_after) / self.dt) - 1)
        while m < last and now - self.deadline(m + 1) > self.late_after:
            m += 1
        while m > first and not now - self.deadline(m) > self.late_after:
            m -= 1
        self.late_steps += max(0, m - first)


class PacedRig(Protocol):
    """What :class:`RealtimePacer` drives: a stepper plus a way to serve the outside world."""

    @property
    def steps(self) -> int:
        """Steps simulated so far."""

    def run(self, count: int) -> bool:
        """Simulate ``count`` steps (never across a publish boundary; publishes when one is reached).

        False when the batch ended early or failed (stop request, solver error): the pacer then
        ends its cycle.
        """

    def wait(self, seconds: float) -> None:
        """Serve callbacks for up to ``seconds`` (may return sooner, e.g. after one callback)."""

    def serve(self) -> None:
        """Serve the callbacks that are ready now, briefly."""


class RealtimePacer:
    """Paces a :class:`PacedRig` to the wall clock: never ahead of it, caught up at full speed when behind.

    Each :meth:`cycle` either waits, serving callbacks, until the next batch is due, or runs
    every step that is due (split at publish boundaries, so each sample goes out as soon as its
    step is done), for at most ``budget`` wall seconds before callbacks get a turn. A batch is
    due when its last step is: a batch ends at the next publish boundary or after
    ``1 + max_wait // dt`` steps, whichever comes first, so no step waits more than
    ``max_wait`` for its batch to start and each sample is computed the moment real time
    reaches it. Behind the wall clock (a stall, a blocking callback, a slow stretch) batches
    follow each other without waiting until the rig has caught up, so a lag is made up at the
    rig's full speed rather than carried. Lateness is counted by the :class:`RealtimeClock`
    against each step's own deadline.

    The pacing runs in the loop that also serves the executor, not in an rclpy timer: a
    wait-set rebuild costs about 0.3-1 ms of CPU here, so a timer at a fraction of the publish
    period spent much of a core on empty wake-ups, and under load the rig settled at a
    constant lag instead of catching up. Waking only when a batch is due costs one wait per
    batch, and commands, services and parameters are handled in the same thread, between
    batches, so they never race a batch.
    """

    def __init__(self, clock: RealtimeClock, decimation: int, max_wait: float, budget: float,
                 now: Callable[[], float] = time.perf_counter) -> None:
        self.clock = clock
        self.decimation = decimation
        self.group = 1 + max(0, int(max_wait / clock.dt + 1e-9))  # steps per batch when on time
        self.budget = budget
        self.now = now

    def batch_end(self, step: int) -> int:
        """The last step of the batch that starts after ``step``."""
        boundary = step + self.decimation - step % self.decimation
        return min(step + self.group, boundary)

    def wake_time(self, step: int) -> float:
        """Wall time at which the batch after ``step`` is due."""
        return self.clock.deadline(self.batch_end(step))

    def cycle(self, rig: PacedRig) -> None:
        """Wait for the next batch, or run what is due (for at most ``budget``), then let callbacks in if behind."""
        now = self.now()
        step = rig.steps
        wake = self.wake_time(step)
        if now < wake:
            rig.wait(wake - now)
            return
        budget_end = now + self.budget
        due = max(self.clock.due_step(now), self.batch_end(step))  # the same step, whatever the rounding
        while step < due:
            ok = rig.run(min(due - step, self.decimation - step % self.decimation))
            now = self.now()
            self.clock.finished(step, rig.steps, now)
            step = rig.steps
            if not ok:
                return
            if now >= budget_end:
                break
            due = self.clock.due_step(now)  # catching up: what fell due meanwhile, in the same budget
        if step < self.clock.due_step(self.now()):
            rig.serve()  # still behind: commands and services get a turn between catch-up batches


class RateMeter:
    """Real-time factor: simulated over wall seconds, overall and over the last window."""

    def __init__(self, sim_time: float) -> None:
        self._wall0 = self._wall = time.perf_counter()
        self._sim0 = self._sim = sim_time
        self.window = float("nan")

    def sample(self, sim_time: float) -> None:
        now = time.perf_counter()
        if now > self._wall:
            self.window = (sim_time - self._sim) / (now - self._wall)
        self._wall, self._sim = now, sim_time

    def overall(self, sim_time: float) -> float:
        wall = time.perf_counter() - self._wall0
        return (sim_time - self._sim0) / wall if wall > 0 else float("nan")


#: SCHED_FIFO priorities :func:`use_realtime_priority` takes (Linux's range; 0 means off)
REALTIME_PRIORITY_RANGE = (1, 99)


def use_realtime_priority(priority: int) -> str | None:
    """Run the calling thread under SCHED_FIFO at ``priority``; returns why not, or None when done.

    On a machine that also runs the controller, ``ros2 topic echo`` and Foxglove, a paced loop
    under the default scheduler waits behind them whenever a core is busy, and its steps come
    late. SCHED_FIFO (what ros2_control and the ROS 2 real-time guides use) runs the loop the
    moment its sleep ends, ahead of every ordinary process. Only this thread is changed: the
    middleware's threads, started earlier, keep the default policy. A FIFO thread that never
    slept could starve the others on its core; the paced loop sleeps whenever it is on time,
    and the kernel keeps 5 % of each second for ordinary threads (``sched_rt_runtime_us``).
    It needs the permission (root, CAP_SYS_NICE, or an ``rtprio`` limit as in
    ``/etc/security/limits.conf``); without it the reason is returned and nothing changes.
    """
    low, high = REALTIME_PRIORITY_RANGE
    if not low <= priority <= high:
        raise ValueError(f"realtime priority {priority} is outside [{low}, {high}]")
    if not hasattr(os, "sched_setscheduler"):
        return "SCHED_FIFO is not available on this platform"
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except PermissionError:
        return (f"no permission for SCHED_FIFO priority {priority} (allow it with an rtprio limit, e.g. "
                f"'@realtime - rtprio {high}' in /etc/security/limits.conf, or CAP_SYS_NICE)")
    except OSError as err:
        return f"SCHED_FIFO priority {priority} refused: {err.strerror or err}"
    return None
