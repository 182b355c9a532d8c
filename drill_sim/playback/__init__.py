"""Using recordings again: export to files, replay timing, re-simulation.

| module | holds |
| --- | --- |
| :mod:`.export` | ``export()``: one CSV or Parquet file per topic (``drill-sim bag export``) |
| :mod:`.replay` | :class:`Recording` and :class:`Pacer`: what a replay sends and when (the ROS publishing is :mod:`drill_sim.ros.player`) |
| :mod:`.resim` | ``resim()``: re-drive the simulator with a recording's commands and compare (``drill-sim resim``) |

Nothing here imports ROS; attributes load on first use (:mod:`drill_sim._lazy`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from drill_sim._lazy import lazy_exports

if TYPE_CHECKING:
    from .replay import Pacer, RecordedTopic, Recording, ReplayStats
    from .resim import FieldError, ResimResult

__all__ = ["FieldError", "Pacer", "RecordedTopic", "Recording", "ReplayStats", "ResimResult"]

__getattr__, __dir__ = lazy_exports(__name__, {
    "FieldError": ".resim",
    "Pacer": ".replay",
    "RecordedTopic": ".replay",
    "Recording": ".replay",
    "ReplayStats": ".replay",
    "ResimResult": ".resim",
})
