"""What every controller sees and returns, and building one by name."""

from __future__ import annotations

import pytest

from drill_sim import config
from drill_sim.controllers import CONTROLLERS, Command, make
from drill_sim.errors import ConfigError


def test_command_needs_exactly_one_of_torque_and_speed() -> None:
    assert Command(torque=1.0).speed is None and Command(speed=2.0).torque is None
    with pytest.raises(ValueError, match="exactly one of torque and speed"):
        Command()
    with pytest.raises(ValueError, match="exactly one of torque and speed"):
        Command(torque=1.0, speed=1.0)


def test_every_controller_is_built_by_its_name_and_an_unknown_name_is_refused() -> None:
    cfg = config.load(None)
    for name, cls in CONTROLLERS.items():
        controller = make(name, cfg, stick_slip_frequency=0.3)
        assert type(controller) is cls and controller.name == name
    with pytest.raises(ConfigError, match="unknown controller 'pid' \\(known: stiff_pi, soft_torque"):
        make("pid", cfg)
