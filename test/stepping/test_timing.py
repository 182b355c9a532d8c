"""Wall-clock bookkeeping of the node: real-time deadlines, late steps, step times, real-time factor."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drill_sim.stepping import timing
from drill_sim.stepping.timing import RateMeter, RealtimeClock, RealtimePacer, StepTimes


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


# ---------------------------------------------------------------------------------- realtime pacing

DT, DECIMATION = 0.002, 5  # the default rig: 2 ms steps, a sample every 10 ms
PERIOD = DT * DECIMATION


class FakeRig:
    """A stepper on the fake wall clock: each step costs ``step_cost`` wall seconds.

    ``stall_at``: the first wait that starts at or after this wall time blocks ``stall`` s
    longer (a callback that blocks), as a stalled executor would.
    """

    def __init__(self, wall: list[float], step_cost: float, serve_cost: float = 0.0, stall_at: float = math.inf,
                 stall: float = 0.0) -> None:
        self.wall, self.step_cost, self.serve_cost = wall, step_cost, serve_cost
        self.stall_at, self.stall = stall_at, stall
        self._steps = 0
        self.batches: list[tuple[int, int, float, float]] = []  # (first step, count, start, end)
        self.samples: list[tuple[int, float]] = []  # (step, wall time published)
        self.serves: list[float] = []

    @property
    def steps(self) -> int:
        return self._steps

    def run(self, count: int) -> bool:
        assert count >= 1 and self._steps % DECIMATION + count <= DECIMATION, "a batch crossed a publish boundary"
        start = self.wall[0]
        self.wall[0] += count * self.step_cost
        self._steps += count
        self.batches.append((self._steps - count, count, start, self.wall[0]))
        if self._steps % DECIMATION == 0:
            self.samples.append((self._steps, self.wall[0]))
        return True

    def wait(self, seconds: float) -> None:
        assert seconds > 0
        if self.wall[0] >= self.stall_at:
            self.wall[0] += self.stall
            self.stall_at = math.inf
        self.wall[0] += seconds

    def serve(self) -> None:
        self.serves.append(self.wall[0])
        self.wall[0] += self.serve_cost


def _pace(wall: list[float], rig: FakeRig, seconds: float, max_wait: float = PERIOD / 4,
          budget: float = 0.05) -> tuple[RealtimeClock, RealtimePacer]:
    clock = RealtimeClock(DT, late_after=PERIOD)
    pacer = RealtimePacer(clock, DECIMATION, max_wait, budget, now=lambda: wall[0])
    end = wall[0] + seconds
    while wall[0] < end:
        pacer.cycle(rig)
    return clock, pacer


def _late_steps(clock: RealtimeClock, rig: FakeRig) -> int:
    """Late steps counted independently: each step against its own deadline, finished at its batch's end."""
    return sum(1 for first, count, _, end in rig.batches for k in range(first + 1, first + count + 1)
               if end - clock.deadline(k) > clock.late_after)


def test_on_time_the_pacer_never_runs_ahead_and_no_step_waits_long(wall: list[float]) -> None:
    rig = FakeRig(wall, step_cost=DT / 4)
    clock, pacer = _pace(wall, rig, 2.0)
    assert pacer.group == 2  # a quarter of a 10 ms period is 2.5 ms: batches of at most two 2 ms steps
    assert rig.steps >= round(2.0 / DT) - 2
    for first, count, start, _ in rig.batches:
        assert start >= clock.deadline(first + count) - 1e-12  # never ahead of the wall clock
        assert start - clock.deadline(first + 1) <= PERIOD / 4 + 1e-12  # no step waited more than max_wait
    for step, published in rig.samples:  # each sample goes out as soon as its step is done
        assert published - clock.deadline(step) <= 2 * DT / 4 + 1e-12
    assert clock.late_steps == 0 == _late_steps(clock, rig)
    assert not rig.serves  # on time, callbacks are served while waiting, not between batches


def test_a_stall_is_caught_up_at_full_speed_and_its_late_steps_counted(wall: list[float]) -> None:
    # a rig three times faster than real time; a callback blocks the loop for 0.5 s at t = 1 s
    rig = FakeRig(wall, step_cost=DT / 3, serve_cost=1e-3, stall_at=wall[0] + 1.0, stall=0.5)
    clock, _ = _pace(wall, rig, 3.0)
    lag = [(published, published - clock.deadline(step)) for step, published in rig.samples]
    stall_end = next(t for t, late in lag if late > 0.4)  # the first sample after the stall
    back = next(t for t, late in lag if t > stall_end and late < PERIOD)
    assert back - stall_end < 1.0  # caught up within one second...
    assert back - stall_end == pytest.approx(0.5 / 2, abs=0.03)  # ...at the full speed: 2 s of lag made up per s
    assert max(late for t, late in lag if t > back) < PERIOD  # and stays caught up
    # every step due during the stall and the catch-up is late, each against its own deadline
    assert clock.late_steps == _late_steps(clock, rig)
    assert 0.5 / DT - DECIMATION <= clock.late_steps <= (0.5 + 0.25) / DT
    # callbacks got their turn during the catch-up, at least once per 50 ms budget
    during = [t for t in rig.serves if stall_end <= t <= back]
    assert len(during) >= (back - stall_end) / 0.05 - 1
    assert all(b - a <= 0.05 + DECIMATION * DT / 3 + 1e-3 + 1e-9 for a, b in zip(during, during[1:]))


def test_a_restarted_clock_is_paced_from_the_restart(wall: list[float]) -> None:
    # e.g. a reset or a recovered solver: real time restarts at the current step, no sprint
    rig = FakeRig(wall, step_cost=DT / 4)
    clock, pacer = _pace(wall, rig, 0.5)
    wall[0] += 3.0  # a long pause the node chose not to make up
    clock.restart(rig.steps)
    batches = len(rig.batches)
    end = wall[0] + 0.5
    while wall[0] < end:
        pacer.cycle(rig)
    assert clock.late_steps == 0
    assert all(start >= clock.deadline(first + count) - 1e-12 for first, count, start, _ in rig.batches[batches:])


@pytest.mark.parametrize("max_wait", [0.0, PERIOD / 4, PERIOD, 1.0])
def test_batches_end_at_publish_boundaries_whatever_the_wait(wall: list[float], max_wait: float) -> None:
    rig = FakeRig(wall, step_cost=DT / 10)
    clock, pacer = _pace(wall, rig, 0.5, max_wait=max_wait)
    assert 1 <= pacer.group and all(count <= min(pacer.group, DECIMATION) for _, count, _, _ in rig.batches)
    assert [step for step, _ in rig.samples] == list(range(DECIMATION, rig.steps + 1, DECIMATION))


def test_a_rig_too_slow_for_real_time_falls_behind_visibly_and_still_serves_callbacks(wall: list[float]) -> None:
    rig = FakeRig(wall, step_cost=2 * DT, serve_cost=1e-3)  # half real time: it can never catch up
    clock, _ = _pace(wall, rig, 2.0)
    assert clock.lag(rig.steps, wall[0]) > 0.9  # about a second behind after two
    assert clock.late_steps == _late_steps(clock, rig) > 0
    assert len(rig.serves) >= 2.0 / (0.05 + DECIMATION * 2 * DT) - 1  # once per budget, never starved


@settings(max_examples=60, deadline=None)
@given(step_cost=st.floats(1e-5, 4 * DT), serve_cost=st.floats(0.0, 0.02), stall_at=st.floats(0.0, 1.0),
       stall=st.floats(0.0, 2.0), max_wait=st.floats(0.0, 3 * PERIOD), budget=st.floats(1e-4, 0.2))
def test_pacing_invariants_hold_for_any_costs_and_stalls(step_cost: float, serve_cost: float, stall_at: float,
                                                         stall: float, max_wait: float, budget: float) -> None:
    """Hostile: any step cost (up to twice real time), callback cost, stall, wait and budget."""
    wall = [1000.0]
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(timing.time, "perf_counter", lambda: wall[0])
        rig = FakeRig(wall, step_cost, serve_cost, stall_at=1000.0 + stall_at, stall=stall)
        clock, _ = _pace(wall, rig, 1.5, max_wait=max_wait, budget=budget)
    for first, count, start, _ in rig.batches:
        assert start >= clock.deadline(first + count) - 1e-9  # never ahead of the wall clock
    assert [step for step, _ in rig.samples] == list(range(DECIMATION, rig.steps + 1, DECIMATION))
    assert clock.late_steps == _late_steps(clock, rig)
    assert clock.lag(rig.steps, wall[0]) >= -1e-9  # the last step done was due already


def test_realtime_priority_is_bounded_and_a_refusal_is_a_reason_not_an_exception(monkeypatch) -> None:
    """Hostile: out-of-range priorities raise; a kernel that refuses SCHED_FIFO gives one line and changes nothing."""
    import os

    from drill_sim.stepping.timing import use_realtime_priority

    for bad in (0, 100, -5):
        with pytest.raises(ValueError, match="outside"):
            use_realtime_priority(bad)
    if not hasattr(os, "sched_setscheduler"):
        assert "not available" in use_realtime_priority(50)
        return

    def refuse(*args):  # noqa: ANN002 - what the kernel says to an unprivileged process
        raise PermissionError(1, "Operation not permitted")

    before = os.sched_getscheduler(0)
    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    reason = use_realtime_priority(50)
    assert reason is not None and "rtprio" in reason and "\n" not in reason
    assert os.sched_getscheduler(0) == before

