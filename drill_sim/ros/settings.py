"""The node's own (start-time) parameters, declared on the node and validated once.

These are read-only after start: changing the stepping mode or the recording path of a
running simulation has no sensible meaning. The *rig* parameters that may change at run time
are handled by :mod:`drill_sim.ros.runtime_params`.

They are declared with dynamic typing and checked here, so ``-p publish_rate:=5`` (an integer
for a float) is simply 5.0 and ``-p set:=notalist`` is one :class:`ConfigError` line instead of
rclpy's ``InvalidParameterTypeException`` traceback. Rates and periods are bounded
(:data:`RATE_RANGE`, :data:`PERIOD_RANGE`): a publish period or control period is one batch of
physics between callbacks, and a day-long one would be a node that answers nothing.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from datetime import datetime, UTC
from enum import Enum
from pathlib import Path
from typing import Any


from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from drill_sim import config as cfg
from drill_sim.errors import ConfigError, InstallError
from drill_sim.io.resources import config_dir
from drill_sim.stepping.timing import REALTIME_PRIORITY_RANGE
from drill_sim.stepping.watchdog import WatchdogAction


class Mode(str, Enum):
    REALTIME = "realtime"  # paced to the wall clock
    FAST = "fast"  # as fast as possible, /clock published
    LOCKSTEP = "lockstep"  # one control period per ~/step or per command


@dataclass(frozen=True)
class NodeSettings:
    config_path: Path | None
    overrides: tuple[str, ...]
    mode: Mode
    publish_rate: float | None  # None: config.output.rate
    control_period: float | None  # None: 1 / publish_rate
    record: Path | None  # None: recording disabled
    watchdog_timeout: float  # simulated seconds; 0 = off
    watchdog_action: WatchdogAction
    watchdog_ramp_rate: float  # rad/s²
    foxglove_port: int = 0  # live Foxglove WebSocket server; 0 = off
    foxglove_host: str = "127.0.0.1"  # address it binds to (DEFAULT_FOXGLOVE_HOST)
    realtime_priority: int = 0  # realtime mode: SCHED_FIFO priority of the loop thread, 1..99; 0 = off


RATE_RANGE = (0.01, 10_000.0)  # Hz: publish_rate (0 = output.rate)
PERIOD_RANGE = (1e-5, 10.0)  # s: control_period (0 = one publish period)
WATCHDOG_MAX_S = 3600.0  # s: watchdog.timeout
DEFAULT_FOXGLOVE_HOST = "127.0.0.1"  # this machine only; another address is an explicit choice


def _read_only(description: str) -> ParameterDescriptor:
    return ParameterDescriptor(description=description, read_only=True, dynamic_typing=True)


def _number(key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{key}: {value!r} is not a number")
    number = float(value)
    if not math.isfinite(number) or number < 0:
        raise ConfigError(f"{key}: {value!r} must be a finite number >= 0")
    return number


def _text(key: str, value: Any) -> str:
    if not isinstance(value, str):
        raise ConfigError(f"{key}: {value!r} is not a string")
    return value


def _port(key: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"{key}: {value!r} is not a whole number (0: off, or a port 1..65535)")
    if not 0 <= value <= 65535:
        raise ConfigError(f"{key}: {value!r} is not 0 (off) or a port 1..65535")
    return value


def _priority(key: str, value: Any) -> int:
    low, high = REALTIME_PRIORITY_RANGE
    if isinstance(value, bool) or not isinstance(value, int) or not (value == 0 or low <= value <= high):
        raise ConfigError(f"{key}: {value!r} is not 0 (off) or a SCHED_FIFO priority {low}..{high}")
    return value


def _within(key: str, value: float, low: float, high: float, unit: str, zero_means: str) -> float:
    if value and not low <= value <= high:
        raise ConfigError(f"{key}: {value:g} {unit} is outside [{low:g}, {high:g}] {unit} (0: {zero_means})")
    return value


def default_config_path() -> Path | None:
    """``config/default.yaml`` of this install, or None (then the built-in defaults apply)."""
    try:
        path = config_dir() / "default.yaml"
    except InstallError:
        return None
    return path if path.is_file() else None


def default_record_path(now: datetime | None = None, pid: int | None = None) -> Path:
    """``runs/sim_node-<UTC time>-<pid>.mcap``: two nodes started in the same second do not collide."""
    stamp = (now or datetime.now(UTC)).strftime("%Y%m%dT%H%M%SZ")
    return Path("runs") / f"sim_node-{stamp}-{os.getpid() if pid is None else pid}.mcap"


def declare(node: Node) -> NodeSettings:
    """Declare the node parameters and return them checked; raises ConfigError on a bad value."""
    get: dict[str, Any] = {
        "config": node.declare_parameter("config", "", _read_only("rig YAML; empty: config/default.yaml")),
        "set": node.declare_parameter("set", [""], _read_only("key=value overrides applied at start")),
        "mode": node.declare_parameter("mode", "realtime", _read_only("realtime | fast | lockstep")),
        "publish_rate": node.declare_parameter("publish_rate", 0.0, _read_only("Hz; 0: output.rate")),
        "control_period": node.declare_parameter("control_period", 0.0, _read_only("s, lockstep; 0: 1/publish_rate")),
        "record": node.declare_parameter("record", "", _read_only("bag path; empty: runs/<time>; none: off")),
        "watchdog.timeout": node.declare_parameter("watchdog.timeout", 0.0, _read_only("s of command silence; 0 off")),
        "watchdog.action": node.declare_parameter("watchdog.action", "hold", _read_only("hold | ramp_down")),
        "watchdog.ramp_rate": node.declare_parameter("watchdog.ramp_rate", 1.0, _read_only("rad/s² for ramp_down")),
        "foxglove_port": node.declare_parameter("foxglove_port", 0, _read_only(
            "live Foxglove WebSocket server port; 0: off")),
        "foxglove_host": node.declare_parameter("foxglove_host", DEFAULT_FOXGLOVE_HOST, _read_only(
            "address the Foxglove server binds to; 127.0.0.1: this machine only")),
        "realtime_priority": node.declare_parameter("realtime_priority", 0, _read_only(
            "realtime mode: SCHED_FIFO priority 1..99 of the pacing loop; 0: off")),
    }
    value = {k: p.value for k, p in get.items()}
    for key in ("config", "mode", "record", "watchdog.action"):
        value[key] = _text(key, value[key])
    overrides = value["set"]
    if isinstance(overrides, str) or not all(isinstance(item, str) for item in (overrides or [])):
        raise ConfigError(f"set: expected a list of key=value strings, e.g. set:=\"['top_drive.inertia=800']\", "
                          f"got {overrides!r}")
    try:
        mode = Mode(value["mode"])
    except ValueError:
        raise ConfigError(f"mode: {value['mode']!r} is not one of realtime, fast, lockstep") from None
    try:
        action = WatchdogAction(value["watchdog.action"])
    except ValueError:
        raise ConfigError(f"watchdog.action: {value['watchdog.action']!r} is not hold or ramp_down") from None
    for key in ("publish_rate", "control_period", "watchdog.timeout", "watchdog.ramp_rate"):
        value[key] = _number(key, value[key])
    _within("publish_rate", value["publish_rate"], *RATE_RANGE, "Hz", "output.rate")
    _within("control_period", value["control_period"], *PERIOD_RANGE, "s", "one publish period")
    _within("watchdog.timeout", value["watchdog.timeout"], 1e-6, WATCHDOG_MAX_S, "s", "off")
    foxglove_port = _port("foxglove_port", value["foxglove_port"])
    foxglove_host = _text("foxglove_host", value["foxglove_host"]).strip() or DEFAULT_FOXGLOVE_HOST
    record_text = value["record"].strip()
    record = None if record_text.lower() == "none" else Path(record_text) if record_text else default_record_path()
    return NodeSettings(
        config_path=Path(value["config"]) if value["config"] else default_config_path(),
        overrides=tuple(item for item in (overrides or []) if item.strip()),
        mode=mode,
        publish_rate=value["publish_rate"] or None,
        control_period=value["control_period"] or None,
        record=record,
        watchdog_timeout=value["watchdog.timeout"],
        watchdog_action=action,
        watchdog_ramp_rate=value["watchdog.ramp_rate"],
        foxglove_port=foxglove_port,
        foxglove_host=foxglove_host,
        realtime_priority=_priority("realtime_priority", value["realtime_priority"]),
    )


def load_config(settings: NodeSettings) -> cfg.Config:
    return cfg.load(settings.config_path, list(settings.overrides))
