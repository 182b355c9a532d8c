"""The rig parameters that may change while a simulator runs, with their current values.

Which keys these are is :data:`~drill_sim.stepping.simulator.RUNTIME_KEYS`; every interface
that lets a user change them mid-run (ROS parameters of ``sim_node``, Foxglove parameters of
the live server) lists them with :func:`runtime_keys` and applies them with
:meth:`Simulator.retune <drill_sim.stepping.simulator.Simulator.retune>`.
"""

from __future__ import annotations

from typing import Any

from drill_sim import config as cfg
from drill_sim.stepping.simulator import RUNTIME_KEYS


def runtime_keys(config: cfg.Config) -> dict[str, Any]:
    """{dotted key: current value} of every leaf that may change at run time."""
    return {key: value for key, value in cfg.flat(config).items() if key.startswith(RUNTIME_KEYS) and value is not None}
