"""Unit factors: rev/min and rad/s, m/h."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drill_sim.units import M_H_PER_M_S, RPM_PER_HZ, rad_s_to_rpm, rpm_to_rad_s


def test_one_revolution_per_minute_is_two_pi_over_sixty_radians_per_second() -> None:
    assert rpm_to_rad_s(60.0) == pytest.approx(2.0 * math.pi, rel=1e-15)
    assert rad_s_to_rpm(math.pi) == pytest.approx(30.0, rel=1e-15)
    speeds = np.array([0.0, 3.0, 9.0])
    np.testing.assert_allclose(rpm_to_rad_s(rad_s_to_rpm(speeds)), speeds, rtol=1e-15)
    assert RPM_PER_HZ * 0.5 == pytest.approx(rad_s_to_rpm(2.0 * math.pi * 0.5), rel=1e-15)  # 0.5 Hz is 30 rpm


def test_rate_of_penetration_in_metres_per_hour() -> None:
    assert 0.01 * M_H_PER_M_S == pytest.approx(36.0)  # 1 cm/s
