"""The top drive's ordinary speed loop as an external controller: the stiff-PI baseline.

T = K_p e + K_i ∫e dt on e = ω_sp − ω_td, saturated at ±T_max, with conditional integration
(the integral freezes while the output saturates), exactly the form of the simulator's internal
drive loop (``drill_sim.physics._kernels.drive_forces``). :meth:`StiffPI.from_config` takes the
config's ``top_drive.speed_kp`` / ``speed_ki`` (30 kN·m·s/rad and 150 kN·m/rad by default), so the
baseline is the drive a rig ships with: its K_p is some 50 times the pipe's impedance ζ, so the
drive is a near-perfect reflector of torsional waves and the string stick-slips.

The only difference from the internal loop is time: the internal loop acts on every
integration step (1 ms, implicitly), this one on the sampled speed once per control period
(10 ms at 100 Hz) with the torque held in between. With K_p/J_td = 60 1/s that is well inside
the sampled loop's stability limit K_p dt/J_td < 2.
"""

from __future__ import annotations

import math

from drill_sim.config import Config

from .base import Command, Controller, Measurement


class PI:
    """Discrete PI with output clamp and conditional-integration anti-windup."""

    def __init__(self, kp: float, ki: float, limit: float) -> None:
        if kp < 0 or ki < 0 or not limit > 0:
            raise ValueError(f"PI gains must be >= 0 and the limit > 0 (kp={kp}, ki={ki}, limit={limit})")
        self.kp, self.ki, self.limit = float(kp), float(ki), float(limit)
        self.integral = 0.0

    def reset(self) -> None:
        self.integral = 0.0

    def __call__(self, error: float, dt: float) -> float:
        integral = self.integral + dt * error
        out = self.kp * error + self.ki * integral
        if out > self.limit:
            return self.limit  # saturated: the integral keeps its old value
        if out < -self.limit:
            return -self.limit
        self.integral = integral
        return out


class StiffPI(Controller):
    """Speed loop with the drive's own (stiff) gains, commanding motor torque."""

    name = "stiff_pi"

    def __init__(self, kp: float, ki: float, max_torque: float) -> None:
        self.pi = PI(kp, ki, max_torque)

    @classmethod
    def from_config(cls, config: Config, kp: float | None = None, ki: float | None = None) -> StiffPI:
        td = config.top_drive
        return cls(td.speed_kp if kp is None else kp, td.speed_ki if ki is None else ki, td.max_torque)

    def reset(self) -> None:
        self.pi.reset()

    def update(self, m: Measurement, dt: float) -> Command:
        if not math.isfinite(m.top_drive_speed):
            raise ValueError(f"top-drive speed is {m.top_drive_speed!r}")
        return Command(torque=self.pi(m.speed_setpoint - m.top_drive_speed, dt))

    def describe(self) -> str:
        return f"stiff PI: K_p = {self.pi.kp:g} N·m·s/rad, K_i = {self.pi.ki:g} N·m/rad"
