"""The stiff-PI baseline: the drive's own loop gains, and the PI's anti-windup."""

from __future__ import annotations

import pytest

from drill_sim import config
from drill_sim.controllers import PI, Measurement, StiffPI, make


def test_stiff_pi_reproduces_the_drive_loop_gains() -> None:
    default = config.load(None)
    ctl = make("stiff_pi", default)
    assert isinstance(ctl, StiffPI)
    assert (ctl.pi.kp, ctl.pi.ki, ctl.pi.limit) == (default.top_drive.speed_kp, default.top_drive.speed_ki,
                                                    default.top_drive.max_torque)
    m = Measurement(0.0, top_drive_speed=2.0, motor_torque=0.0, speed_setpoint=3.0)
    # e = 1, one period 0.01 s: T = K_p + K_i * 0.01
    assert ctl.update(m, 0.01).torque == pytest.approx(30000 + 150000 * 0.01)


def test_pi_antiwindup_freezes_the_integral_while_saturated() -> None:
    pi = PI(1.0, 10.0, 5.0)
    assert pi(100.0, 0.1) == 5.0 and pi.integral == 0.0
    assert pi(1.0, 0.1) == pytest.approx(1.0 + 10.0 * 0.1)
    assert pi(-100.0, 0.1) == -5.0 and pi.integral == pytest.approx(0.1)


@pytest.mark.parametrize(("kp", "ki", "limit"), [(-1.0, 1.0, 1.0), (1.0, -1.0, 1.0), (1.0, 1.0, 0.0)])
def test_pi_refuses_negative_gains_and_a_zero_limit(kp: float, ki: float, limit: float) -> None:
    with pytest.raises(ValueError, match="PI gains must be >= 0 and the limit > 0"):
        PI(kp, ki, limit)
