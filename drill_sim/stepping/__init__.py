"""Time stepping: the simulator, command schedules, the headless loop, the command watchdog, pacing.

| module | holds |
| --- | --- |
| :mod:`.simulator` | :class:`Simulator`: HHT-α steps of the physics model, commands in, :class:`~drill_sim.outputs.Outputs` out |
| :mod:`.schedule` | :class:`Schedule`: setpoints against simulated time (YAML/CSV) |
| :mod:`.runtime` | :func:`runtime_keys`: the rig parameters that may change mid-run, with their values |
| :mod:`.run` | :func:`run_headless` and the :class:`Sink` it writes through; :class:`RunResult`, :class:`Samples` |
| :mod:`.watchdog` | :class:`Watchdog`: what the rig does when its controller goes silent |
| :mod:`.timing` | wall-clock pacing and its figures: :class:`RealtimeClock`, :class:`StepTimes`, :class:`RateMeter` |
| :mod:`.profile` | :func:`step_parts`: Newton iterations per step, the CPU time of a force pass and of a solve |
| :mod:`.warmup` | :func:`warm_up`: every numba kernel compiled or loaded before anything is timed |

Nothing here imports ROS; attributes load on first use (:mod:`drill_sim._lazy`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from drill_sim._lazy import lazy_exports

if TYPE_CHECKING:
    from .run import RunResult, Samples, Sink, run_headless
    from .runtime import runtime_keys
    from .schedule import Schedule, Setpoint
    from .simulator import RUNTIME_KEYS, Simulator
    from .timing import RateMeter, RealtimeClock, StepTimes
    from .warmup import WarmUp, warm_up
    from .watchdog import Watchdog, WatchdogAction

__all__ = [
    "RUNTIME_KEYS",
    "RateMeter",
    "RealtimeClock",
    "RunResult",
    "Samples",
    "Schedule",
    "Setpoint",
    "Simulator",
    "Sink",
    "StepTimes",
    "WarmUp",
    "Watchdog",
    "WatchdogAction",
    "run_headless",
    "runtime_keys",
    "warm_up",
]

__getattr__, __dir__ = lazy_exports(__name__, {
    "RUNTIME_KEYS": ".simulator",
    "RateMeter": ".timing",
    "RealtimeClock": ".timing",
    "RunResult": ".run",
    "Samples": ".run",
    "Schedule": ".schedule",
    "Setpoint": ".schedule",
    "Simulator": ".simulator",
    "Sink": ".run",
    "StepTimes": ".timing",
    "WarmUp": ".warmup",
    "Watchdog": ".watchdog",
    "WatchdogAction": ".watchdog",
    "run_headless": ".run",
    "runtime_keys": ".runtime",
    "warm_up": ".warmup",
})
