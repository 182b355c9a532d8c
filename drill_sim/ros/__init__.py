"""The ROS 2 side of drill_sim: thin node adapters over the layers below, and the only rclpy imports.

| module | holds |
| --- | --- |
| :mod:`.sim_node` | :class:`SimNode` (``sim_node``): a :class:`~drill_sim.stepping.simulator.Simulator` on topics, services and parameters |
| :mod:`.settings`, :mod:`.runtime_params`, :mod:`.commands` | the node's start-time parameters, its run-time rig parameters, its command inputs |
| :mod:`.live` | the node's live Foxglove server (``foxglove_port``): client requests onto the node's ROS paths |
| :mod:`.conversions`, :mod:`.diagnostics` | Outputs -> rclpy messages; the ``diagnostics`` status |
| :mod:`.controller_node` | :class:`ControllerNode`: a :mod:`drill_sim.controllers` controller as a node |
| :mod:`.cil` | ``drill-sim cil``: sim_node and a controller in the loop (scenario and scores: :mod:`drill_sim.cil`) |
| :mod:`.player` | ``drill-sim replay``: a recording republished with its timing |
| :mod:`.tools`, :mod:`.bench` | ``drill-sim pub``/``echo``; the node figures of ``drill-sim bench --node`` |

Nothing outside this package imports rclpy, so the simulator, the recorder, the analysis and
the CLI keep working without a ROS client library. Attributes load on first use.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from drill_sim._lazy import lazy_exports

if TYPE_CHECKING:
    from .cil import HarnessError
    from .cil import run as run_cil
    from .controller_node import ControllerNode
    from .player import replay
    from .sim_node import SimNode

__all__ = ["ControllerNode", "HarnessError", "SimNode", "replay", "run_cil"]

__getattr__, __dir__ = lazy_exports(__name__, {
    "ControllerNode": ".controller_node",
    "HarnessError": ".cil",
    "SimNode": ".sim_node",
    "replay": ".player",
    "run_cil": ".cil:run",
})
