"""Shared test rigs: paths, the short default rig, simple strings with closed-form answers, synthetic samples."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from drill_sim import config
from drill_sim.outputs import BitRegime, LateralStations, Outputs
from drill_sim.units import rad_s_to_rpm

ROOT = Path(__file__).resolve().parents[1]
#: The default rig with a 500 m string: starts in a second, runs at ~5x real time.
SHORT = ["sections.0.length=200"]
#: The recorded run's schedule: 4 rad/s, a ramp to 8 rad/s over 1-2 s, then 6 rad/s.
RECORDED_SCHEDULE = [{"time": 0.0, "top_drive_speed": 4.0}, {"time": 1.0, "top_drive_speed": 8.0, "ramp": True},
                     {"time": 2.0, "top_drive_speed": 6.0}]


def uniform_string(length: float, od: float = 0.127, id_: float = 0.076, element: float = 10.0,
                   **sections: Any) -> config.Config:
    """One uniform section, no mud, no gravity, no axial load, bare bit: the textbook rod/beam.

    Keyword arguments are config sections to merge, e.g. ``bit={"inertia": 50.0}``.
    """
    data: dict[str, Any] = {
        "sections": [{"name": "pipe", "length": length, "outer_diameter": od, "inner_diameter": id_}],
        "mesh": {"max_element_length": element},
        "well": {"vertical_length": 0.0, "gravity": 0.0},
        "mud": {"density": 0.0, "flow_rate": 0.0},
        "bit": {"mass": 0.0, "inertia": 0.0},
        "top_drive": {"initial_hook_load": 0.0},
    }
    for key, value in sections.items():
        data[key] = {**data.get(key, {}), **value}
    return config.from_mapping(data, "test")


def make_outputs(i: int, n_stations: int = 5, dt: float = 0.01) -> Outputs:
    """Sample ``i``: every field a distinct function of ``i`` so mix-ups show."""
    st = np.arange(n_stations, dtype=float)
    y = 1e-3 * np.sin(0.1 * i + st)
    z = 1e-3 * np.cos(0.1 * i + st)
    return Outputs(
        time=i * dt,
        bit_speed=10.0 + 0.1 * i,
        bit_rpm=rad_s_to_rpm(10.0 + 0.1 * i),
        wob=2.0e4 + i,
        tob=1.5e3 - i,
        surface_torque=2.0e3 + 0.5 * i,
        top_drive_speed=12.0 + 0.01 * i,
        top_drive_speed_cmd=12.5,
        motor_torque=2.1e3 + 0.25 * i,
        hook_load=1.0e5 - 3 * i,
        depth_of_cut=1e-3 * (1 + 0.01 * i),
        rop=5e-3 + 1e-6 * i,
        bit_depth=1000.0 + 1e-4 * i,
        regime=BitRegime(i % 4),
        stuck=(i % 4) == BitRegime.STICK,
        lateral=LateralStations(
            axial_position=100.0 * (st + 1),
            y=y,
            z=z,
            radial=np.hypot(y, z),
            contact_force=np.where(st == 2, 50.0 + i, 0.0),
        ),
    )
