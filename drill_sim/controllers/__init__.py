"""Reference stick-slip controllers as plain Python (no ROS): ``update(measurement, dt) -> Command``.

* :class:`~.pi.StiffPI`: the drive's ordinary speed loop (baseline; lets stick-slip happen);
* :class:`~.soft.SoftTorque` / :class:`~.soft.SoftSpeed`: PI tuned for impedance matching;
* :class:`~.ztorque.ZTorque`: stiff loop, setpoint corrected by pipe torque / ζ.

:func:`make` builds one by name from a config; ``drill_sim.ros.controller_node`` runs any of
them as a ROS 2 node.
"""

from __future__ import annotations

from drill_sim.config import Config
from drill_sim.errors import ConfigError

from .base import Command, Controller, Measurement
from .pi import PI, StiffPI
from .soft import SoftSpeed, SoftTorque, soft_gains
from .tuning import StringParameters, string_parameters
from .ztorque import ZTorque

CONTROLLERS: dict[str, type[Controller]] = {
    "stiff_pi": StiffPI, "soft_torque": SoftTorque, "soft_speed": SoftSpeed, "ztorque": ZTorque,
}


def make(name: str, config: Config, stick_slip_frequency: float | None = None) -> Controller:
    """The controller ``name`` (a key of :data:`CONTROLLERS`) tuned for ``config``."""
    if name not in CONTROLLERS:
        raise ConfigError(f"controller: unknown controller {name!r} (known: {', '.join(CONTROLLERS)})")
    if name == "stiff_pi":
        return StiffPI.from_config(config)
    tuned: dict[str, type[SoftTorque | ZTorque]] = {"soft_torque": SoftTorque, "soft_speed": SoftSpeed,
                                                    "ztorque": ZTorque}
    return tuned[name](string_parameters(config, stick_slip_frequency))


__all__ = ["CONTROLLERS", "PI", "Command", "Controller", "Measurement", "SoftSpeed", "SoftTorque", "StiffPI",
           "StringParameters", "ZTorque", "make", "soft_gains", "string_parameters"]
