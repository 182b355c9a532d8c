"""Analysis of synthetic signals whose metrics are known in closed form.

Signal: the bit sticks for ``stick`` s each ``period``, then a triangle up to ``peak`` and back
(as test/test_metrics.py). With threshold 0.1 rad/s and slope peak / (slip / 2) the stuck time
per cycle is stick + 2 · 0.1 / slope. Tolerances: exact signals 1e-9 (severity, stick time,
cycle period: piecewise-linear, crossings interpolated), spectral period 1 %; with noise
(σ = 0.02 rad/s, below the threshold) severity 3 %, stick fraction 2 %, period 1 %.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from drill_sim.analysis import metrics as m
from drill_sim.analysis import rundata, windows

PERIOD, STICK, PEAK, CYCLES, DT = 4.0, 1.0, 6.0, 6, 0.01


def trapezoid(period=PERIOD, stick=STICK, peak=PEAK, cycles=CYCLES, dt=DT):
    t = np.arange(0.0, cycles * period + dt / 2, dt)
    phase = np.mod(t, period)
    slip = period - stick
    x = np.where(phase < stick, 0.0, peak * (1.0 - np.abs(2.0 * (phase - stick) / slip - 1.0)))
    return t, x


def expected_stick_per_cycle(threshold=0.1):
    slope = PEAK / ((PERIOD - STICK) / 2.0)
    return STICK + 2.0 * threshold / slope


def test_whole_run_metrics_of_exact_stick_slip() -> None:
    t, x = trapezoid()
    mean = PEAK * (PERIOD - STICK) / (2.0 * PERIOD)
    run = rundata.from_arrays(t, x, np.full_like(t, mean), wob=np.full_like(t, 1e5), tob=np.full_like(t, 5e3),
                              rop=np.full_like(t, 0.01), bit_radius=0.1)
    a = windows.analyze(run, window=8.0)
    w = a.whole
    assert w["severity"] == pytest.approx(PEAK / (2 * mean), rel=1e-3)  # mean of samples vs exact mean
    assert w["stick_fraction"] == pytest.approx(expected_stick_per_cycle() / PERIOD, rel=1e-9)
    assert w["stick_time"] == pytest.approx(CYCLES * expected_stick_per_cycle(), rel=1e-9)
    assert w["stick_cycles"] == CYCLES  # onsets at 4k - 0.025 s, k = 1..6
    assert w["period_cycle"] == pytest.approx(PERIOD, rel=1e-9)
    assert w["period_cycle_std"] == pytest.approx(0.0, abs=1e-9)
    assert w["period_spectral"] == pytest.approx(PERIOD, rel=0.01)
    assert w["peak_ratio"] == pytest.approx(PEAK / mean, rel=1e-9)
    area = math.pi * 0.1**2
    assert w["mse"] == pytest.approx(1e5 / area + np.mean(x) * 5e3 / (area * 0.01), rel=1e-9)
    assert w["wob_mean"] == pytest.approx(1e5) and w["tob_peak"] == pytest.approx(5e3)
    # rolling windows of two periods: every window sees the same severity and period
    assert len(a.windows) == 5
    for row in a.windows:
        assert row["severity"] == pytest.approx(w["severity"], rel=0.01)
        assert row["period_spectral"] == pytest.approx(PERIOD, rel=0.05)
        assert row["stick_fraction"] == pytest.approx(w["stick_fraction"], abs=0.02)


def test_noisy_stick_slip_within_tolerance() -> None:
    t, x = trapezoid(cycles=10)
    rng = np.random.default_rng(1)
    noisy = x + rng.normal(0.0, 0.02, x.size)
    run = rundata.from_arrays(t, noisy, np.full_like(t, 2.25))
    w = windows.analyze(run).whole
    mean = PEAK * (PERIOD - STICK) / (2.0 * PERIOD)
    assert w["severity"] == pytest.approx(PEAK / (2 * mean), rel=0.03)
    assert w["stick_fraction"] == pytest.approx(expected_stick_per_cycle() / PERIOD, rel=0.02)
    assert w["period_spectral"] == pytest.approx(PERIOD, rel=0.01)
    assert w["period_cycle"] == pytest.approx(PERIOD, rel=0.01)
    assert w["stick_cycles"] == 10


def test_a_stuck_bit_rattling_across_the_threshold_is_one_cycle() -> None:
    t, x = trapezoid()
    phase = np.mod(t, PERIOD)
    rattle = (phase > 0.4) & (phase < 0.45)  # a 50 ms excursion to 0.3 rad/s in each stick
    x = np.where(rattle, 0.3, x)
    run = rundata.from_arrays(t, x, np.full_like(t, 2.25))
    w = windows.analyze(run).whole
    assert m.stick_onsets(t, x).size > CYCLES  # the raw onsets see the rattles
    assert w["stick_cycles"] == CYCLES
    assert w["period_cycle"] == pytest.approx(PERIOD, rel=1e-9)


def test_steady_drilling_has_no_stick_slip() -> None:
    t = np.arange(0.0, 20.0, 0.01)
    run = rundata.from_arrays(t, np.full_like(t, 5.0), np.full_like(t, 5.0))
    w = windows.analyze(run).whole
    assert w["severity"] == 0.0 and w["stick_fraction"] == 0.0 and w["stick_cycles"] == 0
    assert math.isnan(w["period_cycle"]) and math.isnan(w["period_spectral"]) and math.isnan(w["mse"])
    assert w["peak_ratio"] == pytest.approx(1.0)


@pytest.mark.parametrize("sign, direction", [(1.0, "forward"), (-1.0, "backward")])
def test_whirl_direction_and_contact(sign: float, direction: str) -> None:
    t = np.arange(0.0, 10.0, 0.01)
    omega = 2.0  # rad/s orbit, drive 4 rad/s: whirl ratio ±0.5, 3.2 revolutions
    y = 0.01 + 0.002 * np.cos(sign * omega * t)
    z = 0.002 * np.sin(sign * omega * t)
    force = np.where(np.mod(t, 1.0) < 0.25, 100.0, 0.0)
    lat = rundata.Lateral(t, np.array([100.0]), y[:, None], z[:, None], np.hypot(y, z)[:, None], force[:, None])
    run = rundata.from_arrays(t, np.full_like(t, 4.0), np.full_like(t, 4.0), lateral=lat)
    a = windows.analyze(run)
    st = a.stations[0]
    assert st["whirl"] == direction
    assert st["whirl_ratio"] == pytest.approx(sign * 0.5, rel=0.01)
    assert st["contact_fraction"] == pytest.approx(0.25, abs=0.01)
    assert st["peak_radial"] == pytest.approx(0.012, rel=1e-3)
    assert a.whole["peak_contact_force"] == 100.0


def test_a_pipe_resting_on_the_wall_has_undetermined_whirl() -> None:
    t = np.arange(0.0, 10.0, 0.01)
    rng = np.random.default_rng(2)
    w = m.whirl(t, 0.04 + 1e-7 * rng.normal(size=t.size), 1e-7 * rng.normal(size=t.size), 4.0)
    assert w.direction == "undetermined"
