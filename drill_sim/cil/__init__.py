"""Controller in the loop without ROS: scenarios, and the scores of a recorded run.

| module | holds |
| --- | --- |
| :mod:`.scenario` | :class:`Scenario` (a YAML scenario file, validated), :class:`ScenarioError` |
| :mod:`.results` | :class:`CilResult`, the scores of a recording, the side-by-side table |

The ROS part, starting ``sim_node`` and the controller and relaying their topics, is
:mod:`drill_sim.ros.cil`; its pytest fixture ``cil_run`` is :mod:`drill_sim.testing`.
"""

from __future__ import annotations

from .results import SCORE_KEYS, SCORE_UNITS, CilResult, format_results, score_recording
from .scenario import Scenario, ScenarioError

__all__ = ["SCORE_KEYS", "SCORE_UNITS", "CilResult", "Scenario", "ScenarioError", "format_results", "score_recording"]
