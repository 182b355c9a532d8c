"""ZTorque: the stiff speed loop with its setpoint corrected by the pipe torque over ζ.

Reference: Dwars, "Simulating stick-slip mitigation with Z-Torque", SPE/IADC 173037, 2015
(Shell's Z-Torque), after Kyllingstad & Halsey 1988.

A torsional wave in the pipe carries torque T = ζ ω (ζ = I_p sqrt(Gρ)). If the surface end
moves at ω_td = ω_sp − T_pipe/ζ, an arriving wave meets exactly the boundary speed that a
semi-infinite pipe would have: it is absorbed instead of reflected. The drive itself stays
stiff (its own gains, ``top_drive.speed_kp/ki``), so it follows that corrected setpoint
closely:

* pipe torque estimate T_pipe = T_motor − J_td dω_td/dt (motor torque minus what accelerates
  the drive; the speed derivative is the backward difference over the control period);
* band-pass around the stick-slip frequency: mean removed below 0.7 f_s (the on-bottom torque
  and the slow wind-up from rest must not slow the drive for good), smoothed above 3 f_s
  (measurement noise, axial and higher modes). The band is narrow on purpose: with a wider one
  (f_s/4 .. 4 f_s) the wind-up ramp before breakaway leaks through, the setpoint is corrected
  to 0 and the drive stalls (measured on the stick-slip scenario: stuck 60 % of the time
  instead of 5 %);
* ω_ref = ω_sp − gain · T_bp / ζ, ``gain`` = 1 for exact matching, the correction clamped to
  ±``max_correction``·ω_sp and ω_ref ≥ 0 (the drive never reverses);
* T_motor = PI_stiff(ω_ref − ω_td).

Retuning: ζ of the top section from the config (``tuning.string_parameters``), f_s from
``drill-sim modes``; the stiff gains are the drive's. For the default string the band is
0.17 – 0.72 Hz; for the scenarios' 1.5 km string 0.31 – 1.32 Hz.
"""

from __future__ import annotations

import math

from drill_sim.config import Config

from .base import Command, Controller, Measurement
from .pi import PI
from .tuning import BandPass, StringParameters, string_parameters


class ZTorque(Controller):
    name = "ztorque"

    def __init__(self, params: StringParameters, gain: float = 1.0, band: tuple[float, float] = (0.7, 3.0),
                 max_correction: float = 1.0, torque_source: str = "motor") -> None:
        if torque_source not in ("motor", "surface"):
            raise ValueError(f"torque_source must be motor or surface, not {torque_source!r}")
        self.torque_source = torque_source
        self.params = params
        self.gain = gain
        self.max_correction = max_correction
        f = params.stick_slip_frequency
        self.band = BandPass(band[0] * f, band[1] * f)
        self.pi = PI(params.speed_kp, params.speed_ki, params.max_torque)
        self._last_speed: float | None = None
        self.pipe_torque = 0.0
        self.reference = 0.0

    @classmethod
    def from_config(cls, config: Config, **kwargs) -> ZTorque:
        f_s = kwargs.pop("stick_slip_frequency", None)
        return cls(string_parameters(config, f_s), **kwargs)

    def reset(self) -> None:
        self.band.reset()
        self.pi.reset()
        self._last_speed = None

    def update(self, m: Measurement, dt: float) -> Command:
        if not (math.isfinite(m.top_drive_speed) and math.isfinite(m.motor_torque)):
            raise ValueError(f"measurement not finite: {m}")
        accel = 0.0 if self._last_speed is None else (m.top_drive_speed - self._last_speed) / dt
        self._last_speed = m.top_drive_speed
        if self.torque_source == "surface":  # a torque sub measures the pipe torque directly
            self.pipe_torque = m.surface_torque
        else:
            self.pipe_torque = m.motor_torque - self.params.drive_inertia * accel
        correction = self.gain * self.band(self.pipe_torque, dt) / self.params.zeta
        limit = self.max_correction * abs(m.speed_setpoint)
        correction = min(max(correction, -limit), limit)
        self.reference = max(0.0, m.speed_setpoint - correction)
        return Command(torque=self.pi(self.reference - m.top_drive_speed, dt))

    def describe(self) -> str:
        return (f"ztorque: ζ = {self.params.zeta:g} N·m·s/rad, band {self.band.mean.omega / (2 * math.pi):.3g}–"
                f"{self.band.smooth.omega / (2 * math.pi):.3g} Hz, stiff PI K_p = {self.pi.kp:g}, K_i = {self.pi.ki:g}")
