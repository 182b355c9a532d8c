"""What every reference controller sees and returns, independent of ROS.

A controller is a plain object with ``update(measurement, dt) -> Command`` called once per
control period ``dt`` [s]. It sees only what a rig measures at surface (:class:`Measurement`:
top-drive speed, motor and surface torque, hook load; the bit speed only when a downhole tool
is configured, else NaN) plus the driller's speed setpoint, and returns a top-drive command:
a motor torque (torque mode, replacing the drive's internal PI) or a speed setpoint (the
drive's own speed loop then acts).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Measurement:
    time: float  # s
    top_drive_speed: float  # rad/s
    motor_torque: float  # N·m, the drive's motor torque
    surface_torque: float = math.nan  # N·m, torque in the pipe at surface (torque sub), if measured
    hook_load: float = math.nan  # N
    bit_speed: float = math.nan  # rad/s, downhole tool only (NaN: not measured)
    speed_setpoint: float = 0.0  # rad/s, the driller's drive-speed setpoint


@dataclass(frozen=True)
class Command:
    """Exactly one of ``torque`` (N·m, torque mode) and ``speed`` (rad/s, speed mode)."""

    torque: float | None = None
    speed: float | None = None

    def __post_init__(self) -> None:
        if (self.torque is None) == (self.speed is None):
            raise ValueError("a Command sets exactly one of torque and speed")


class Controller(ABC):
    """Base class: ``update`` once per control period; ``reset`` to the initial state."""

    name = "controller"

    @abstractmethod
    def update(self, m: Measurement, dt: float) -> Command:
        """The command for this control period, from what the rig measured."""

    def reset(self) -> None:
        pass

    def describe(self) -> str:
        """One line with the gains, for logs and reports."""
        return self.name
