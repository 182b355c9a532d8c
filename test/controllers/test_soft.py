"""The controllers' math against closed forms (no ROS, no simulation)."""

from __future__ import annotations

import math

import pytest

from drill_sim import config
from drill_sim.controllers import PI, Command, Measurement, SoftSpeed, SoftTorque, StiffPI, ZTorque, make, soft_gains
from drill_sim.controllers.tuning import BandPass, FrequencyEstimator, string_parameters
from drill_sim.physics.modal import modal_analysis
from drill_sim.physics.sections import Section


@pytest.fixture(scope="module")
def default():
    return config.load(None)


def test_soft_torque_gains_for_the_default_string(default) -> None:
    s, mat = default.sections[0], default.material
    zeta = Section(s.outer_diameter, s.inner_diameter, mat.youngs_modulus, mat.poisson_ratio, mat.density).torsional_impedance
    g = mat.youngs_modulus / (2 * (1 + mat.poisson_ratio))
    ip = math.pi / 32 * (s.outer_diameter**4 - s.inner_diameter**4)
    assert zeta == pytest.approx(ip * math.sqrt(g * mat.density), rel=1e-12)
    f_s = modal_analysis(default, count=1, kinds=("torsional",))[0].frequency
    ctl = make("soft_torque", default)
    assert isinstance(ctl, SoftTorque)
    assert ctl.pi.kp == pytest.approx(zeta, rel=1e-12)
    assert ctl.pi.ki == pytest.approx((2 * math.pi * f_s) ** 2 * default.top_drive.inertia, rel=1e-12)
    # the drive's reactance ωJ − K_i/ω vanishes at f_s
    w = 2 * math.pi * f_s
    assert w * default.top_drive.inertia - ctl.pi.ki / w == pytest.approx(0.0, abs=1e-9)
    assert soft_gains(zeta, 500.0, 0.25) == (zeta, pytest.approx((math.pi / 2) ** 2 * 500.0))


def test_stiff_pi_reproduces_the_drive_loop_gains(default) -> None:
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


def test_ztorque_lowers_the_setpoint_by_torque_over_zeta(default) -> None:
    params = string_parameters(default, 0.5)
    z = ZTorque(params, band=(1e-6, 1e6))  # nearly all-pass: the mean is kept, no smoothing
    z.update(Measurement(0.0, 3.0, 0.0, speed_setpoint=3.0), 0.01)
    z.update(Measurement(0.01, 3.0, 280.0, speed_setpoint=3.0), 0.01)  # torque step, no acceleration
    assert z.reference == pytest.approx(3.0 - 280.0 / params.zeta, rel=1e-3)
    assert isinstance(z.update(Measurement(0.02, 3.0, 280.0, speed_setpoint=3.0), 0.01), Command)


def test_soft_speed_follows_the_measured_frequency(default) -> None:
    params = string_parameters(default, 0.3)
    s = SoftSpeed(params)
    dt, f = 0.01, 0.45
    for k in range(3000):
        t = k * dt
        s.update(Measurement(t, 3.0, 10000.0 + 8000.0 * math.sin(2 * math.pi * f * t), speed_setpoint=3.0), dt)
    assert s.frequency == pytest.approx(f, rel=0.03)
    assert s.pi.ki == pytest.approx((2 * math.pi * s.frequency) ** 2 * params.drive_inertia)


def test_command_needs_exactly_one_of_torque_and_speed() -> None:
    with pytest.raises(ValueError):
        Command()
    with pytest.raises(ValueError):
        Command(torque=1.0, speed=1.0)
