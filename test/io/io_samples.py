"""Synthetic Outputs samples shared by the io tests and their child processes."""

from __future__ import annotations

import numpy as np

from drill_sim.outputs import BitRegime, LateralStations, Outputs


def make_outputs(i: int, n_stations: int = 5, dt: float = 0.01) -> Outputs:
    """Sample ``i``: every field a distinct function of ``i`` so mix-ups show."""
    st = np.arange(n_stations, dtype=float)
    y = 1e-3 * np.sin(0.1 * i + st)
    z = 1e-3 * np.cos(0.1 * i + st)
    return Outputs(
        time=i * dt,
        bit_speed=10.0 + 0.1 * i,
        bit_rpm=(10.0 + 0.1 * i) * 60 / (2 * np.pi),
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
