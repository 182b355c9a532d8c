"""ZTorque: the stiff loop's setpoint lowered by the pipe torque over ζ, within its limits."""

from __future__ import annotations

import pytest

from drill_sim import config
from drill_sim.controllers import Measurement, ZTorque
from drill_sim.controllers.tuning import string_parameters


@pytest.fixture(scope="module")
def params():
    return string_parameters(config.load(None), 0.5)


def test_ztorque_lowers_the_setpoint_by_torque_over_zeta(params) -> None:
    z = ZTorque(params, band=(1e-6, 1e6))  # nearly all-pass: the mean is kept, no smoothing
    z.update(Measurement(0.0, 3.0, 0.0, speed_setpoint=3.0), 0.01)
    z.update(Measurement(0.01, 3.0, 280.0, speed_setpoint=3.0), 0.01)  # torque step, no acceleration
    assert z.reference == pytest.approx(3.0 - 280.0 / params.zeta, rel=1e-3)


def test_the_correction_is_clamped_so_the_drive_never_reverses(params) -> None:
    z = ZTorque(params, band=(1e-6, 1e6))
    z.update(Measurement(0.0, 3.0, 0.0, speed_setpoint=3.0), 0.01)
    command = z.update(Measurement(0.01, 3.0, 1e6, speed_setpoint=3.0), 0.01)  # a huge pipe torque
    assert z.reference == 0.0  # 3 − 1e6/ζ clamped at max_correction · ω_sp, then at 0
    assert command.torque == -params.max_torque  # the stiff loop brakes towards 0, at the motor's limit
    z.update(Measurement(0.02, 3.0, -1e6, speed_setpoint=3.0), 0.01)
    assert z.reference == pytest.approx(6.0)  # the other way: at most ω_sp + max_correction · ω_sp


def test_pipe_torque_is_the_motor_torque_less_what_accelerates_the_drive(params) -> None:
    z = ZTorque(params)
    z.update(Measurement(0.0, 3.0, 8000.0, speed_setpoint=3.0), 0.01)
    z.update(Measurement(0.01, 3.1, 8000.0, speed_setpoint=3.0), 0.01)  # accelerating at 10 rad/s²
    assert z.pipe_torque == pytest.approx(8000.0 - params.drive_inertia * 10.0, rel=1e-9)
    surface = ZTorque(params, torque_source="surface")
    surface.update(Measurement(0.0, 3.0, 5000.0, surface_torque=4200.0, speed_setpoint=3.0), 0.01)
    assert surface.pipe_torque == 4200.0
    with pytest.raises(ValueError, match="torque_source must be motor or surface"):
        ZTorque(params, torque_source="bit")
