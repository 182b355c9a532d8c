"""Wall-clock bookkeeping for the node: step-time percentiles, late steps, real-time factor.

Kept apart from the node so that the benchmark reports exactly what ``diagnostics`` reports.
A step is *late* when it finishes more than one publish period after the wall time at which
real time reached it (start + k·Δt): its sample then reaches subscribers noticeably late.
"""

from __future__ import annotations

import math
import time
from collections import deque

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

    def due_step(self, now: float) -> int:
        """The step index real time has reached at wall time ``now``."""
        return self.start_step + int((now - self.wall_start) / self.dt)

    def lag(self, step: int, now: float) -> float:
        """Seconds the simulation is behind the wall clock (negative: ahead)."""
        return now - (self.wall_start + (step - self.start_step) * self.dt)

    def finished(self, first: int, last: int, now: float) -> None:
        """Steps ``first+1 .. last`` were completed at wall time ``now``; count the late ones."""
        # step k is late if now - (wall_start + (k - start_step)·dt) > late_after
        late_below = self.start_step + (now - self.wall_start - self.late_after) / self.dt
        self.late_steps += max(0, min(last, math.ceil(late_below) - 1) - first)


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
