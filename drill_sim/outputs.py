"""What the simulator reports after each output sample: the measurable state of the rig.

One :class:`Outputs` per sample. Every quantity is SI (rad/s, N, N·m, m, s) except where the
field name says otherwise (``bit_rpm``). These records are what the recorder writes, what the
ROS node publishes and what the analysis reads, so the field names are the vocabulary shared
by every layer above the physics.

The field lists below are *derived* from these dataclasses (:data:`SCALAR_FIELDS`,
:data:`STATION_FIELDS`, :data:`FIELD_DTYPES`): the in-memory samples of a run, the
``drill/state`` and ``lateral/state`` messages and the reader's columns all take their
names from here, and ``msg_defs/msg/DrillState.msg`` is checked against them by a test.
"""

from __future__ import annotations

import typing
from dataclasses import dataclass, fields
from enum import IntEnum

import numpy as np


class BitRegime(IntEnum):
    """Bit-rock regime of eqs 14-15 of the paper (Richard-Germay-Detournay law)."""

    OFF_BOTTOM = 0  # d <= 0: no bit forces
    CUTTING = 1  # Omega > 0, d > 0: cutting + wear flats
    STICK = 2  # Omega = 0, d > 0: the bit is held by the wear-flat/cutting capacity
    SLIDING = 3  # Omega > 0, d = 0: wear-flat friction only, no cutting


@dataclass(frozen=True)
class LateralStations:
    """Lateral motion at the sensor stations (the paper's rig had five).

    Arrays all have one entry per station.
    """

    axial_position: np.ndarray  # x of the station along the string from the top [m]
    y: np.ndarray  # vertical displacement of the pipe centre (up positive) [m]
    z: np.ndarray  # horizontal displacement across the hole [m]
    radial: np.ndarray  # sqrt(y^2 + z^2) [m]
    contact_force: np.ndarray  # wall normal force on the station's node [N]


@dataclass(frozen=True)
class Outputs:
    """One output sample of the simulated rig."""

    time: float  # simulated time [s]
    bit_speed: float  # bit angular speed Omega_b [rad/s]
    bit_rpm: float  # bit speed [rev/min]
    wob: float  # weight on bit, compressive positive [N]
    tob: float  # torque on bit, resisting rotation positive [N·m]
    surface_torque: float  # torque in the string just below the top drive [N·m]
    top_drive_speed: float  # top-drive angular speed [rad/s]
    top_drive_speed_cmd: float  # speed command in force [rad/s]
    motor_torque: float  # motor torque applied to the top-drive inertia [N·m]
    hook_load: float  # hook load in force [N]
    depth_of_cut: float  # depth of cut per revolution d [m]
    rop: float  # rate of penetration [m/s]
    bit_depth: float  # bit position along the hole (drilled length) [m]
    regime: BitRegime
    stuck: bool  # bit stick flag (|Omega_b| below the stick threshold)
    lateral: LateralStations


#: The scalar fields of a sample besides ``time``, in declaration order: the fields of the
#: ``DrillState`` message after its header, and the columns of a run's samples.
SCALAR_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(Outputs) if f.name not in ("time", "lateral"))
#: The per-station fields of :class:`LateralStations` (the ``LateralStation`` message).
STATION_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(LateralStations))

_DTYPE_OF_TYPE: dict[object, type[np.generic]] = {float: np.float64, BitRegime: np.uint8, bool: np.bool_}
#: numpy dtype of ``time`` and of every scalar field (float64; ``regime`` uint8; ``stuck`` bool).
FIELD_DTYPES: dict[str, type[np.generic]] = {
    name: _DTYPE_OF_TYPE[kind]
    for name, kind in typing.get_type_hints(Outputs).items()
    if name == "time" or name in SCALAR_FIELDS
}
