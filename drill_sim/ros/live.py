"""``sim_node``'s live Foxglove server (parameter ``foxglove_port``): the node's paths, no new ones.

:class:`~drill_sim.io.live.LiveServer` serves the topics; what a Foxglove client sends takes
the path the same request takes over ROS, on the executor's thread (a guard condition wakes
the executor when a request is queued, so a client waits no longer than a ROS caller would):

* a command → :meth:`CommandInputs.receive <drill_sim.ros.commands.CommandInputs.receive>`
  (validated, recorded, counted, feeds the watchdog, advances a lockstep node);
* ``<node>/reset`` and ``<node>/step`` → the ``~/reset`` and ``~/step`` service callbacks,
  with the requests and responses in the ROS types' own CDR;
* a parameter update → ``set_parameters_atomically`` on the node itself, so the ROS
  parameter callback validates, applies, logs and records it and ``ros2 param get`` agrees.
  Parameters are named as ``foxglove_bridge`` names ROS parameters: ``/sim_node.bit.rgd.friction``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from drill_sim_msgs.srv import Step
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message, serialize_message
from std_srvs.srv import Trigger

from drill_sim import config as cfg
from drill_sim.errors import ConfigError
from drill_sim.io.live import LiveServer
from drill_sim.stepping.runtime import runtime_keys

if TYPE_CHECKING:
    from drill_sim.ros.sim_node import SimNode


def start(node: SimNode) -> LiveServer:
    """Start the node's live server on ``foxglove_host:foxglove_port``; raises LiveServerError."""
    settings = node.settings
    name = node.get_fully_qualified_name()
    logger = node.get_logger()

    def run_requests() -> None:  # on the executor's thread, woken by the guard condition
        server.poll()

    def warn(text: str) -> None:
        logger.warning(text)

    guard = node.create_guard_condition(run_requests)
    server = LiveServer(
        settings.foxglove_port, settings.foxglove_host, namespace=node.get_namespace(), name=name,
        on_command=lambda topic, value: node.inputs.receive(topic, value),  # inputs are made after start
        parameters=lambda: runtime_keys(node.sim.config),
        set_parameters=lambda updates: _set_parameters(node, updates),
        parameter_prefix=f"{name}.", wake=guard.trigger, warn=warn,
    )
    server.add_service(f"{name}/reset", "std_srvs/srv/Trigger",
                       lambda request: serialize_message(node._on_reset(Trigger.Request(), Trigger.Response())))
    server.add_service(f"{name}/step", "drill_sim_msgs/srv/Step", lambda request: serialize_message(
        node._on_step(deserialize_message(request, Step.Request), Step.Response())))
    server.start()
    server.publish_config(cfg.dump(node.sim.config), node.now_s())
    return server


def _set_parameters(node: SimNode, updates: dict[str, Any]) -> None:
    result = node.set_parameters_atomically([Parameter(key, value=value) for key, value in updates.items()])
    if not result.successful:
        raise ConfigError(result.reason)
