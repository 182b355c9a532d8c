"""The filters and the frequency estimator the controllers tune themselves with."""

from __future__ import annotations

import math

import pytest

from drill_sim.controllers.tuning import BandPass, FrequencyEstimator


def test_band_pass_rejects_a_constant_and_passes_the_centre_frequency() -> None:
    bp = BandPass(0.7 * 0.5, 3.0 * 0.5)
    out = [bp(20000.0, 0.01) for _ in range(2000)]
    assert abs(out[-1]) < 1e-6
    bp = BandPass(0.7 * 0.5, 3.0 * 0.5)
    dt, f = 0.01, 0.5
    ys = [bp(1000.0 + math.sin(2 * math.pi * f * k * dt), dt) for k in range(4000)]
    amp = max(abs(y) for y in ys[2000:])
    # |H| of (s/(s+a)) · (b/(s+b)) at ω: ω/sqrt(ω²+a²) · b/sqrt(ω²+b²)
    w, a, b = 2 * math.pi * f, 2 * math.pi * 0.35, 2 * math.pi * 1.5
    assert amp == pytest.approx(w / math.hypot(w, a) * b / math.hypot(w, b), rel=0.02)


def test_frequency_estimator_measures_a_sine() -> None:
    est = FrequencyEstimator(1.0, 0.1, 3.0)
    dt = 0.01
    for k in range(2000):
        f = est(k * dt, math.sin(2 * math.pi * 0.4 * k * dt))
    assert f == pytest.approx(0.4, rel=0.01)


def test_frequency_estimator_ignores_periods_outside_its_band() -> None:
    est = FrequencyEstimator(0.5, 0.3, 1.0)
    for k in range(2000):
        est(k * 0.01, math.sin(2 * math.pi * 2.0 * k * 0.01))  # 2 Hz: above the band
    assert est.frequency == 0.5
