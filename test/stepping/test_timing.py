"""Wall-clock bookkeeping of the node: real-time deadlines, late steps, step times, real-time factor."""

from __future__ import annotations

import math

import pytest

from drill_sim.stepping import timing
from drill_sim.stepping.timing import RateMeter, RealtimeClock, StepTimes


@pytest.fixture
def wall(monkeypatch: pytest.MonkeyPatch) -> list[float]:
    """The wall clock the timing module reads, set by the test (``wall[0]`` seconds)."""
    now = [1000.0]
    monkeypatch.setattr(timing.time, "perf_counter", lambda: now[0])
    return now


def test_realtime_clock_maps_steps_to_wall_deadlines(wall: list[float]) -> None:
    clock = RealtimeClock(dt=0.25, late_after=1.0, start_step=100)
    assert clock.due_step(1000.0) == 100 and clock.due_step(1001.3) == 105  # whole steps only
    assert clock.lag(105, 1001.3) == pytest.approx(0.05)  # step 105 was due at 1001.25
    assert clock.lag(110, 1001.3) == pytest.approx(-1.2)  # ahead of the wall clock
    wall[0] = 2000.0
    clock.restart(300)  # e.g. after a solver stall: real time starts again from here
    assert clock.due_step(2000.0) == 300 and clock.due_step(2000.6) == 302


def test_a_step_is_late_when_it_finishes_more_than_late_after_past_its_deadline(wall: list[float]) -> None:
    clock = RealtimeClock(dt=0.25, late_after=1.0, start_step=0)
    # steps 1..10 finish at wall 1002.0: step k was due at 1000 + k/4, late if that is before 1001.0
    clock.finished(0, 10, 1002.0)
    assert clock.late_steps == 3  # steps 1, 2, 3 (step 4 is exactly 1.0 s past: not late)
    clock.finished(10, 12, 1002.0)  # due at 1002.75 and 1003.0: in time
    assert clock.late_steps == 3
    clock.finished(12, 20, 1010.0)  # all eight were due before 1009.0
    assert clock.late_steps == 11


def test_step_times_give_each_step_of_a_batch_the_batch_mean() -> None:
    times = StepTimes(size=4)
    assert all(math.isnan(p) for p in times.percentiles())
    times.add(0.008, steps=4)  # four steps of 2 ms
    times.add(0.010)
    assert times.total_steps == 5
    p50, p100 = times.percentiles((50, 100))
    assert p100 == pytest.approx(0.010) and p50 == pytest.approx(0.002)  # the ring holds the last four
    times.add(0.001, steps=4)
    assert times.percentiles((100,)) == (pytest.approx(0.00025),)


def test_rate_meter_reports_the_window_and_the_whole_run(wall: list[float]) -> None:
    meter = RateMeter(sim_time=10.0)
    assert math.isnan(meter.window)
    wall[0] += 2.0
    meter.sample(14.0)  # 4 simulated s in 2 wall s
    assert meter.window == pytest.approx(2.0)
    wall[0] += 1.0
    meter.sample(14.5)
    assert meter.window == pytest.approx(0.5)
    assert meter.overall(14.5) == pytest.approx(4.5 / 3.0)
