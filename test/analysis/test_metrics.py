"""Stick-slip metrics on synthetic signals whose answers are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drill_sim.analysis import metrics as m


def _trapezoid_stick_slip(period: float = 4.0, stick: float = 1.0, peak: float = 6.0, dt: float = 0.01,
                          cycles: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """Bit speed 0 for ``stick`` s, then a triangle up to ``peak`` and back over the rest."""
    t = np.arange(0.0, cycles * period + dt / 2, dt)
    phase = np.mod(t, period)
    slip = period - stick
    x = np.where(phase < stick, 0.0, peak * (1.0 - np.abs(2.0 * (phase - stick) / slip - 1.0)))
    return t, x


def test_stick_time_of_a_piecewise_linear_signal_is_exact() -> None:
    # 0 -> 1 rad/s linearly over 10 s: below 0.1 rad/s for exactly the first second
    t = np.linspace(0.0, 10.0, 7)  # samples need not fall on the crossing
    x = t / 10.0
    assert m.stick_time(t, x, 0.1) == pytest.approx(1.0, rel=1e-12)
    assert m.stick_fraction(t, x, 0.1) == pytest.approx(0.1, rel=1e-12)
    np.testing.assert_allclose(m.stick_intervals(t, x, 0.1), [[0.0, 1.0]], rtol=1e-12)


def test_backward_spin_is_not_stuck() -> None:
    t = np.array([0.0, 1.0, 2.0])
    x = np.array([-2.0, 0.0, 2.0])  # crosses zero: stuck only within ±0.1 of it
    assert m.stick_time(t, x, 0.1) == pytest.approx(0.1)
    np.testing.assert_allclose(m.stick_intervals(t, x, 0.1), [[0.95, 1.05]])


def test_trapezoid_stick_slip() -> None:
    t, x = _trapezoid_stick_slip(period=4.0, stick=1.0, peak=6.0)
    threshold = 0.1
    # per cycle: 1 s flat at 0, plus the ramps' time under 0.1 rad/s: 2 · (0.1/6) · 1.5 s
    per_cycle = 1.0 + 2.0 * (threshold / 6.0) * 1.5
    intervals = m.stick_intervals(t, x, threshold)
    assert len(intervals) == 7  # six stick phases and the start of a seventh at the last sample
    np.testing.assert_allclose(np.diff(intervals[1:-1], axis=1).ravel(), per_cycle, rtol=1e-9)
    np.testing.assert_allclose(intervals[1:, 0], 4.0 * np.arange(1, 7) - 0.025, atol=1e-9)
    assert m.stick_time(t, x, threshold) == pytest.approx(np.sum(np.diff(intervals, axis=1)), rel=1e-12)
    onsets = m.stick_onsets(t, x, threshold)
    assert onsets[0] == pytest.approx(3.975)  # the phase at t = 0 is cut by the record: not an onset
    period = m.stick_slip_period(t, x, threshold)
    assert period.onsets == pytest.approx(4.0, rel=1e-9)
    assert period.onset_count == 6
    assert period.spectral == pytest.approx(4.0, rel=0.01)


def test_min_duration_drops_short_dips() -> None:
    t = np.array([0.0, 1.0, 1.01, 1.02, 3.0, 4.0, 6.0])
    x = np.array([5.0, 5.0, 0.0, 5.0, 5.0, 0.0, 0.0])
    assert len(m.stick_intervals(t, x, 0.1)) == 2
    kept = m.stick_intervals(t, x, 0.1, min_duration=0.5)
    np.testing.assert_allclose(kept, [[3.98, 6.0]])


def test_spectral_period_of_a_sine_with_trend() -> None:
    t = np.arange(0.0, 20.0, 0.01)
    x = 3.0 + 0.2 * t + np.sin(2.0 * math.pi * t / 2.5)
    assert m.spectral_period(t, x) == pytest.approx(2.5, rel=2e-3)


def test_spectral_period_accepts_uneven_samples() -> None:
    rng = np.random.default_rng(0)
    t = np.sort(rng.uniform(0.0, 30.0, 3000))
    assert m.spectral_period(t, np.sin(2.0 * math.pi * t / 3.0)) == pytest.approx(3.0, rel=5e-3)


def test_severity_and_peak_ratio() -> None:
    t = np.arange(0.0, 10.0, 0.001)
    x = 3.0 + 3.0 * np.sin(2.0 * math.pi * t)  # 0 .. 6 about a mean of 3: severity 1
    assert m.severity(x) == pytest.approx(1.0, rel=1e-3)
    assert m.severity(np.full(10, 3.0)) == 0.0
    assert m.peak_ratio(x, np.full_like(x, 3.0)) == pytest.approx(2.0, rel=1e-6)
    assert math.isnan(m.severity(np.zeros(5)))
    assert math.isnan(m.peak_ratio(x, np.zeros_like(x)))


def test_no_stick_and_degenerate_inputs() -> None:
    t = np.linspace(0.0, 10.0, 101)
    x = np.full_like(t, 3.0)
    assert m.stick_time(t, x) == 0.0
    assert m.stick_intervals(t, x).shape == (0, 2)
    period = m.stick_slip_period(t, x)
    assert math.isnan(period.onsets) and math.isnan(period.spectral) and period.onset_count == 0
    assert m.stick_time(t, np.zeros_like(t)) == pytest.approx(10.0)
    with pytest.raises(ValueError, match="strictly increasing"):
        m.stick_time(np.array([0.0, 0.0]), np.array([1.0, 1.0]))
