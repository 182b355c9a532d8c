"""SoftTorque / SoftSpeed: the drive's speed PI tuned for impedance matching.

Reference: Kyllingstad & Halsey, "A study of slip/stick motion of the bit", SPE Drilling
Engineering 3(4), 1988, and Kyllingstad & Nessjøen, "A new stick-slip prevention system",
SPE/IADC 119660, 2009 (SoftSpeed); Kyllingstad, "A comparison of stick-slip mitigation tools",
SPE/IADC 184658, 2017.

Seen from the pipe, a PI speed loop with inertia J_td is the mechanical impedance
Z(jω) = K_p + j(ωJ_td − K_i/ω). A torsional wave arriving at the surface is absorbed, not
reflected, when Z = ζ (the pipe's characteristic impedance). So:

* K_p = ζ = I_p sqrt(Gρ) of the top section (the real part: damping matched to the pipe);
* K_i = (2π f_s)² J_td, which makes the reactance ωJ_td − K_i/ω zero at the stick-slip
  frequency f_s, so at f_s the drive is a pure damper ζ.

For the default string (ζ = 561 N·m·s/rad, J_td = 500 kg·m², f_s = 0.241 Hz) that is
K_p = 561 N·m·s/rad and K_i = 1143 N·m/rad, against the stiff drive's 30000 and 150000; for the
scenarios' 1.5 km string (``sections.0.length=1200``, f_s = 0.441 Hz) K_i = 3845 N·m/rad.

Retuning for another string: K_p from the config's top section (``tuning.string_parameters``),
f_s from ``drill-sim modes`` (first torsional line) or measured online. ``SoftTorque`` uses the
modal f_s; ``SoftSpeed`` starts from it and follows the frequency of the measured pipe torque
(upward zero crossings of the band-passed estimate T_m − J_td dω/dt), re-placing K_i each cycle.
"""

from __future__ import annotations

import math

from drill_sim.config import Config

from .base import Command, Controller, Measurement
from .pi import PI
from .tuning import BandPass, FrequencyEstimator, StringParameters, string_parameters


def soft_gains(zeta: float, drive_inertia: float, f_s: float) -> tuple[float, float]:
    """(K_p, K_i) of impedance matching: K_p = ζ, K_i = (2π f_s)² J_td."""
    return zeta, (2.0 * math.pi * f_s) ** 2 * drive_inertia


class SoftTorque(Controller):
    """PI speed loop with K_p = ζ, K_i = (2π f_s)² J_td, commanding motor torque."""

    name = "soft_torque"

    def __init__(self, params: StringParameters, kp_factor: float = 1.0, online: bool = False) -> None:
        self.params = params
        self.kp_factor = kp_factor
        kp, ki = soft_gains(params.zeta, params.drive_inertia, params.stick_slip_frequency)
        self.pi = PI(kp * kp_factor, ki, params.max_torque)
        self.online = online
        f = params.stick_slip_frequency
        self.band = BandPass(f / 4.0, 4.0 * f)
        self.estimator = FrequencyEstimator(f, f / 3.0, 3.0 * f, deadband=0.02 * params.max_torque)
        self._last_speed: float | None = None

    @classmethod
    def from_config(cls, config: Config, **kwargs) -> SoftTorque:
        f_s = kwargs.pop("stick_slip_frequency", None)
        return cls(string_parameters(config, f_s), **kwargs)

    def reset(self) -> None:
        self.pi.reset()
        self.band.reset()
        self.estimator.reset()
        self._last_speed = None

    @property
    def frequency(self) -> float:
        return self.estimator.frequency

    def update(self, m: Measurement, dt: float) -> Command:
        if not math.isfinite(m.top_drive_speed):
            raise ValueError(f"top-drive speed is {m.top_drive_speed!r}")
        if self.online:
            accel = 0.0 if self._last_speed is None else (m.top_drive_speed - self._last_speed) / dt
            self._last_speed = m.top_drive_speed
            pipe = self.band(m.motor_torque - self.params.drive_inertia * accel, dt)
            f = self.estimator(m.time, pipe)
            self.pi.ki = (2.0 * math.pi * f) ** 2 * self.params.drive_inertia
        return Command(torque=self.pi(m.speed_setpoint - m.top_drive_speed, dt))

    def describe(self) -> str:
        return (f"{self.name}: K_p = {self.pi.kp:g} N·m·s/rad (ζ = {self.params.zeta:g}), "
                f"K_i = {self.pi.ki:g} N·m/rad (f_s = {self.frequency:.4g} Hz, J_td = {self.params.drive_inertia:g})")


class SoftSpeed(SoftTorque):
    """SoftTorque's gains with f_s measured online from the pipe torque."""

    name = "soft_speed"

    def __init__(self, params: StringParameters, kp_factor: float = 1.0, online: bool = True) -> None:
        super().__init__(params, kp_factor, online)
