"""Unit conversions at the edges: SI inside, these only where a person reads or types a value.

The core computes in SI (rad/s, N, N·m, m, m/s). Rotary speed is shown and accepted in rev/min
as drillers use it, and ROP is shown in m/h; every such factor is written here once.
"""

from __future__ import annotations

import math
from typing import TypeVar

import numpy as np

RAD_S_PER_RPM = 2.0 * math.pi / 60.0  # 1 rev/min in rad/s
RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)  # 1 rad/s in rev/min
RPM_PER_HZ = 60.0  # 1 rev/s in rev/min: a natural frequency as the rotary speed that excites it
M_H_PER_M_S = 3600.0  # 1 m/s in m/h (rate of penetration)

Value = TypeVar("Value", float, np.ndarray)


def rpm_to_rad_s(rpm: Value) -> Value:
    """Rotary speed [rev/min] -> angular speed [rad/s] (a number or an array)."""
    return rpm * RAD_S_PER_RPM


def rad_s_to_rpm(rad_s: Value) -> Value:
    """Angular speed [rad/s] -> rotary speed [rev/min] (a number or an array)."""
    return rad_s * RPM_PER_RAD_S
