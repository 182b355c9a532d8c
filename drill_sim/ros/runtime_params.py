"""Rig parameters that may change while the node runs, as ROS parameters.

Every config key that :data:`~drill_sim.stepping.simulator.RUNTIME_KEYS` allows to change
mid-run is declared under its dotted config name (``bit.rgd.intrinsic_specific_energy``).
Values given with ``-p`` at start are applied as start-time overrides (before the simulator
exists); a later ``ros2 param set`` goes through :meth:`Simulator.retune`, which validates
the whole config and changes nothing on error, so the set-parameters callback can simply try
it and report the :class:`~drill_sim.errors.ConfigError` message as the rejection reason.

Typing is dynamic (an integer for a float key is fine, pydantic does the checking), because
``ros2 param set ... 160000000`` sends an integer and a type-mismatch refusal would hide the
real reason. What is not one number is refused by this module before the config sees it, with
the type named: an array (``'[1,2]'``), a boolean (``true``), bytes. A refusal never raises out
of the callback (an exception there would kill the node): anything unexpected is refused too.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from drill_sim import config as cfg
from drill_sim.errors import ConfigError
from drill_sim.stepping.runtime import runtime_keys
from drill_sim.stepping.simulator import Simulator


def declare_start_values(node: Node, config: cfg.Config) -> cfg.Config:
    """Declare the runtime keys with the config's values; apply any ``-p`` overrides given at start."""
    current = runtime_keys(config)
    given: dict[str, Any] = {}
    for key, value in current.items():
        declared = node.declare_parameter(key, value, ParameterDescriptor(dynamic_typing=True,
                                                                          description="rig parameter (run-time)"))
        if declared.value != value:
            given[key] = declared.value
    return cfg.with_overrides(config, given) if given else config


class RuntimeParameters:
    """Applies ROS parameter updates to the simulator; ``on_change(config_yaml)`` records them."""

    def __init__(self, node: Node, sim: Simulator, on_change: Callable[[cfg.Config], None]) -> None:
        self._node = node
        self._sim = sim
        self._on_change = on_change
        self._keys = set(runtime_keys(sim.config))
        self.rejected = 0
        node.add_on_set_parameters_callback(self._on_set)

    def _refuse(self, reason: str) -> SetParametersResult:
        self.rejected += 1
        self._node.get_logger().warning(f"parameter update refused: {reason}")
        return SetParametersResult(successful=False, reason=reason)

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        ours = [p for p in params if p.name in self._keys]
        if not ours:
            return SetParametersResult(successful=True)
        for p in ours:
            kind = p.type_
            if kind not in (Parameter.Type.DOUBLE, Parameter.Type.INTEGER, Parameter.Type.STRING):
                name = kind.name.lower().replace("_", " ")
                return self._refuse(f"{p.name}: a {name} value is not accepted (expected one number)")
        updates = {p.name: p.value for p in ours}
        try:
            before = self._sim.config
            new = self._sim.retune(updates)  # validates everything first; no change on error
        except ConfigError as err:
            return self._refuse(str(err).removeprefix("parameter update: "))
        except Exception as err:  # noqa: BLE001 - a bug here must refuse the update, not kill the rig
            return self._refuse(f"{', '.join(updates)}: {type(err).__name__}: {err}")
        if new is not before:
            changed = ", ".join(f"{k}={v}" for k, v in updates.items())
            self._node.get_logger().info(f"parameters changed at t = {self._sim.time:.3f} s: {changed}")
            self._on_change(new)
        return SetParametersResult(successful=True)
