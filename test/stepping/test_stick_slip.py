"""Stick-slip of the default field rig: it sticks, the paper's trend holds, and it is converged.

These runs are the slowest tests (about 1.5 min together); each run is made once per session.

Trend (paper §3.1, Fig. 7): the peak bit speed over the drive speed falls as the drive speed
rises (paper: 4.0 at 35.7 rpm, 2.43 at 89.3 rpm). Here, on the built-in rig: 2.8-3.3 at 3 rad/s
(29 rpm, irregular stick-slip, as the paper also finds at low speed; the peak of so irregular a
record moves with the Newton iterate's path: 2.80 at the default solver.tolerance, 3.15 at
1e-7) and 2.40 at 9 rad/s (86 rpm, a regular limit cycle). The test asks for a drop of 0.25.

Convergence: on the regular cycle at 9 rad/s, halving the time step and halving the element
length each change the stick-slip period by less than 1 % and the peak bit speed by less than
2 % (observed at the default Δt = 2 ms: period 0.1 % for both, peak 0.6 % and 0.8 %).
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from drill_sim import config
from drill_sim.analysis import metrics
from drill_sim.stepping.simulator import Simulator

pytestmark = pytest.mark.slow
LOW, HIGH = 3.0, 9.0  # drive speeds [rad/s]
SETTLED = 20.0  # s: after the first break-loose of the string
PERIOD_TOLERANCE, PEAK_TOLERANCE = 0.01, 0.02


@functools.cache
def run(speed: float, *overrides: str, duration: float = 45.0) -> tuple[np.ndarray, np.ndarray]:
    sim = Simulator(config.load(None, [f"top_drive.initial_speed_cmd={speed}", *overrides]))
    times, speeds = [], []
    while sim.time < duration - 1e-9:
        sim.advance(0.01)
        times.append(sim.time)
        speeds.append(sim.outputs().bit_speed)
    t, w = np.array(times), np.array(speeds)
    keep = t > SETTLED
    return t[keep], w[keep]


def cycle(speed: float, *overrides: str) -> tuple[float, float]:
    """(stick-slip period from stick onsets [s], peak bit speed [rad/s])."""
    t, w = run(speed, *overrides)
    onsets = metrics.stick_intervals(t, w, threshold=0.1, min_duration=0.3)[:, 0]
    return float(np.diff(onsets).mean()), float(w.max())


def test_default_rig_sticks_at_low_drive_speed_and_overshoots_twice_the_drive() -> None:
    t, w = run(LOW)
    assert metrics.stick_fraction(t, w, 0.1) > 0.1  # the bit stands still for part of each cycle
    assert w.min() < 0.1
    assert w.max() > 2.0 * LOW


def test_peak_ratio_falls_at_higher_drive_speed() -> None:
    low_ratio = run(LOW)[1].max() / LOW
    high_ratio = run(HIGH)[1].max() / HIGH
    assert high_ratio < low_ratio - 0.25
    t, w = run(HIGH)
    assert metrics.stick_fraction(t, w, 0.1) > 0.05  # still stick-slip, only milder


@pytest.mark.parametrize("refined", ["solver.time_step=0.001", "mesh.max_element_length=5"])
def test_stick_slip_cycle_is_converged_in_time_step_and_element_length(refined: str) -> None:
    period, peak = cycle(HIGH)
    fine_period, fine_peak = cycle(HIGH, refined)
    assert fine_period == pytest.approx(period, rel=PERIOD_TOLERANCE)
    assert fine_peak == pytest.approx(peak, rel=PEAK_TOLERANCE)
