"""A controller-in-the-loop scenario: the rig, the driller's commands, formation changes, scoring span.

Scenario file (YAML, ``config/scenarios/``)::

    description: ...
    config: default.yaml            # relative to the scenario file, or config/ of this install
    set: [sections.0.length=1200]   # overrides
    duration: 30                    # s (``--duration`` overrides)
    score_from: 10                  # s: scores over [score_from, end] (start-up excluded)
    commands:                       # drill_sim.stepping.schedule entries: top_drive_speed/_rpm, hook_load
      - {time: 0, top_drive_speed: 3.0}
    formation:                      # parameter changes at a time
      - {time: 15, set: {bit.rgd.intrinsic_specific_energy: 1.6e8}}

The drive is the controller's: ``commands`` may set the driller's speed setpoint and the hook
load, not a torque. Every problem is a one-line :class:`ScenarioError` naming the file and key;
the config is loaded at once, so a bad ``set`` fails before any process starts.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from drill_sim import config as cfg
from drill_sim.errors import DrillSimError
from drill_sim.io.resources import config_dir
from drill_sim.stepping.schedule import HOOK_LOAD, SPEED, Schedule

KEYS = ("description", "config", "set", "duration", "score_from", "commands", "formation")
DEFAULT_DURATION = 30.0  # s


class ScenarioError(DrillSimError):
    """A scenario file, key or value that cannot be used."""


def _number(value: Any, where: str, minimum: float = 0.0, allow_minimum: bool = True) -> float:
    """A finite number >= ``minimum`` (> if not ``allow_minimum``); YAML reads ``1.6e8`` as a string."""
    if isinstance(value, bool):
        raise ScenarioError(f"{where}: {value!r} is not a number")
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ScenarioError(f"{where}: {value!r} is not a number") from None
    if not math.isfinite(number) or number < minimum or (number == minimum and not allow_minimum):
        bound = f" {'>=' if allow_minimum else '>'} {minimum:g}" if math.isfinite(minimum) else ""
        raise ScenarioError(f"{where}: {value!r} must be a finite number{bound}")
    return number


@dataclass(frozen=True)
class Scenario:
    path: Path
    description: str
    config_path: Path | None  # None: the built-in defaults
    overrides: list[str]
    duration: float  # [s]
    score_from: float  # [s]
    schedule: Schedule  # the driller's setpoint and the hook load
    formation: list[tuple[float, dict[str, float]]]  # (time [s], {config key: value}), by time

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Scenario:
        path = Path(path)
        if not path.is_file():
            raise ScenarioError(f"{path}: scenario file not found")
        data = cfg.read_yaml(path, ScenarioError) or {}
        if not isinstance(data, dict):
            raise ScenarioError(f"{path}: a scenario is a mapping of {', '.join(KEYS)}")
        unknown = set(data) - set(KEYS)
        if unknown:
            raise ScenarioError(f"{path}: unknown key(s) {', '.join(sorted(map(str, unknown)))}")
        config_path = None
        if data.get("config"):
            config_path = path.parent / str(data["config"])
            if not config_path.is_file():
                config_path = config_dir() / str(data["config"])
        overrides = data.get("set") or []
        if not isinstance(overrides, list) or not all(isinstance(item, str) for item in overrides):
            raise ScenarioError(f"{path}: set: expected a list of key=value strings")
        schedule = Schedule.from_entries(data.get("commands"), str(path))
        if any(p.channel not in (SPEED, HOOK_LOAD) for p in schedule.setpoints):
            raise ScenarioError(f"{path}: commands: only top_drive_speed/top_drive_rpm and hook_load (the "
                                "controller commands the drive)")
        scenario = cls(
            path=path,
            description=str(data.get("description", "")),
            config_path=config_path,
            overrides=list(overrides),
            duration=_number(data.get("duration", DEFAULT_DURATION), f"{path}: duration", allow_minimum=False),
            score_from=_number(data.get("score_from", 0.0), f"{path}: score_from"),
            schedule=schedule,
            formation=_formation(data.get("formation"), path),
        )
        scenario.config()  # refuse a bad config now
        return scenario

    def config(self) -> cfg.Config:
        return cfg.load(self.config_path, self.overrides)

    def setpoint(self, t: float) -> float:
        """The driller's drive-speed setpoint at ``t`` [rad/s] (0 before the first entry)."""
        return self.schedule.commands_at(t).get(SPEED, 0.0)


def _formation(items: Any, path: Path) -> list[tuple[float, dict[str, float]]]:
    if items is None:
        return []
    if not isinstance(items, list):
        raise ScenarioError(f"{path}: formation: expected a list of {{time: T, set: {{key: value}}}}")
    changes = []
    for i, item in enumerate(items):
        where = f"{path}: formation[{i}]"
        if not isinstance(item, dict) or set(item) != {"time", "set"} or not isinstance(item["set"], dict):
            raise ScenarioError(f"{where}: expected {{time: T, set: {{key: value}}}}")
        values = {str(key): _number(value, f"{where}.set.{key}", -math.inf) for key, value in item["set"].items()}
        changes.append((_number(item["time"], f"{where}.time"), values))
    return sorted(changes, key=lambda change: change[0])
