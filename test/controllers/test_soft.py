"""SoftTorque / SoftSpeed: the tuned drive absorbs torsional waves at the stick-slip frequency."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drill_sim import config
from drill_sim.controllers import Measurement, SoftSpeed, SoftTorque, make
from drill_sim.controllers.tuning import StringParameters, string_parameters
from drill_sim.physics.modal import modal_analysis


@pytest.fixture(scope="module")
def default() -> config.Config:
    return config.load(None)


def drive_impedance(params: StringParameters, frequency: float, dt: float = 1e-3, amplitude: float = 1000.0) -> complex:
    """Z = −T̂_pipe / ω̂ of the drive (inertia J_td under SoftTorque) forced by a pipe torque at ``frequency``.

    The drive is simulated in closed loop (J_td dω/dt = T_motor − T_pipe, the controller sampled
    every ``dt``); after the start-up transient the speed is fitted with cos/sin over whole periods.
    """
    ctl, inertia = SoftTorque(params), params.drive_inertia
    period = 1.0 / frequency
    n_settle, n_fit = int(round(6 * period / dt)), int(round(3 * period / dt))
    speed, times, speeds = 0.0, [], []
    for k in range(n_settle + n_fit):
        t = k * dt
        torque = ctl.update(Measurement(t, speed, 0.0, speed_setpoint=0.0), dt).torque
        assert torque is not None
        speed += dt * (torque - amplitude * math.sin(2 * math.pi * frequency * t)) / inertia
        if k >= n_settle:
            times.append(t + dt)
            speeds.append(speed)
    w = 2 * math.pi * frequency * np.array(times)
    (c, s), *_ = np.linalg.lstsq(np.column_stack([np.cos(w), np.sin(w)]), np.array(speeds), rcond=None)
    return -(-1j * amplitude) / (c - 1j * s)  # phasors: T_pipe = A sin ωt -> −iA, ω(t) -> c − is


def test_soft_torque_gains_for_the_default_string(default: config.Config) -> None:
    s, mat = default.sections[0], default.material
    g = mat.youngs_modulus / (2 * (1 + mat.poisson_ratio))
    zeta = math.pi / 32 * (s.outer_diameter**4 - s.inner_diameter**4) * math.sqrt(g * mat.density)  # I_p sqrt(Gρ)
    f_s = modal_analysis(default, count=1, kinds=("torsional",))[0].frequency
    ctl = make("soft_torque", default)
    assert isinstance(ctl, SoftTorque)
    assert ctl.pi.kp == pytest.approx(zeta, rel=1e-12)
    assert ctl.pi.ki == pytest.approx((2 * math.pi * f_s) ** 2 * default.top_drive.inertia, rel=1e-12)


def test_at_the_stick_slip_frequency_the_drive_is_a_pure_damper_matched_to_the_pipe(default: config.Config) -> None:
    params = string_parameters(default, 0.25)
    z = drive_impedance(params, 0.25)
    assert z.real == pytest.approx(params.zeta, rel=0.02)  # matched: the wave is absorbed, not reflected
    assert abs(z.imag) < 0.03 * params.zeta
    stiff = drive_impedance(params, 0.75)  # off tune the drive's reactance ωJ − K_i/ω reflects the wave
    assert stiff.imag == pytest.approx(2 * math.pi * 0.75 * params.drive_inertia * (1 - (0.25 / 0.75) ** 2),
                                       rel=0.03)


def test_soft_speed_follows_the_measured_frequency(default: config.Config) -> None:
    params = string_parameters(default, 0.3)
    s = SoftSpeed(params)
    dt, f = 0.01, 0.45
    for k in range(3000):
        t = k * dt
        s.update(Measurement(t, 3.0, 10000.0 + 8000.0 * math.sin(2 * math.pi * f * t), speed_setpoint=3.0), dt)
    assert s.frequency == pytest.approx(f, rel=0.03)
    assert s.pi.ki == pytest.approx((2 * math.pi * s.frequency) ** 2 * params.drive_inertia)
