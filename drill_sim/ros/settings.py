"""The node's own (start-time) parameters, declared on the node and validated once.

These are read-only after start: changing the stepping mode or the recording path of a
running simulation has no sensible meaning. The *rig* parameters that may change at run time
are handled by :mod:`drill_sim.ros.runtime_params`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import datetime, timezone
from enum import Enum
from pathlib import Path

from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.node import Node

from drill_sim import config as cfg
from drill_sim.errors import ConfigError
from drill_sim.io.errors import BagError
from drill_sim.io.resources import config_dir


class Mode(str, Enum):
    REALTIME = "realtime"  # paced to the wall clock
    FAST = "fast"  # as fast as possible, /clock published
    LOCKSTEP = "lockstep"  # one control period per ~/step or per command


class WatchdogAction(str, Enum):
    HOLD = "hold"  # keep the last command
    RAMP_DOWN = "ramp_down"  # ramp the speed command to 0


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
    foxglove_host: str = "127.0.0.1"  # address it binds to


def _read_only(description: str, kind: int) -> ParameterDescriptor:
    return ParameterDescriptor(description=description, read_only=True, type=kind)


def default_config_path() -> Path | None:
    """``config/default.yaml`` of this install, or None (then the built-in defaults apply)."""
    try:
        path = config_dir() / "default.yaml"
    except BagError:
        return None
    return path if path.is_file() else None


def default_record_path(now: datetime | None = None) -> Path:
    stamp = (now or datetime.now(timezone.utc)).strftime("%Y%m%dT%H%M%SZ")
    return Path("runs") / f"sim_node-{stamp}.mcap"


def declare(node: Node) -> NodeSettings:
    """Declare the node parameters and return them checked; raises ConfigError on a bad value."""
    s, d, i = ParameterType.PARAMETER_STRING, ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_STRING_ARRAY
    get = {
        "config": node.declare_parameter("config", "", _read_only("rig YAML; empty: config/default.yaml", s)),
        "set": node.declare_parameter("set", [""], _read_only("key=value overrides applied at start", i)),
        "mode": node.declare_parameter("mode", "realtime", _read_only("realtime | fast | lockstep", s)),
        "publish_rate": node.declare_parameter("publish_rate", 0.0, _read_only("Hz; 0: output.rate", d)),
        "control_period": node.declare_parameter("control_period", 0.0, _read_only("s, lockstep; 0: 1/publish_rate", d)),
        "record": node.declare_parameter("record", "", _read_only("bag path; empty: runs/<time>; none: off", s)),
        "watchdog.timeout": node.declare_parameter("watchdog.timeout", 0.0, _read_only("s of command silence; 0 off", d)),
        "watchdog.action": node.declare_parameter("watchdog.action", "hold", _read_only("hold | ramp_down", s)),
        "watchdog.ramp_rate": node.declare_parameter("watchdog.ramp_rate", 1.0, _read_only("rad/s² for ramp_down", d)),
        "foxglove_port": node.declare_parameter("foxglove_port", 0, _read_only(
            "live Foxglove WebSocket server port; 0: off", ParameterType.PARAMETER_INTEGER)),
        "foxglove_host": node.declare_parameter("foxglove_host", "127.0.0.1", _read_only(
            "address the Foxglove server binds to; 127.0.0.1: this machine only", s)),
    }
    value = {k: p.value for k, p in get.items()}
    try:
        mode = Mode(value["mode"])
    except ValueError:
        raise ConfigError(f"mode: {value['mode']!r} is not one of realtime, fast, lockstep") from None
    try:
        action = WatchdogAction(value["watchdog.action"])
    except ValueError:
        raise ConfigError(f"watchdog.action: {value['watchdog.action']!r} is not hold or ramp_down") from None
    for key in ("publish_rate", "control_period", "watchdog.timeout", "watchdog.ramp_rate"):
        if not math.isfinite(value[key]) or value[key] < 0:
            raise ConfigError(f"{key}: {value[key]!r} must be a finite number >= 0")
    if not 0 <= value["foxglove_port"] <= 65535:
        raise ConfigError(f"foxglove_port: {value['foxglove_port']!r} is not 0 (off) or a port 1..65535")
    record_text = value["record"].strip()
    record = None if record_text.lower() == "none" else Path(record_text) if record_text else default_record_path()
    return NodeSettings(
        config_path=Path(value["config"]) if value["config"] else default_config_path(),
        overrides=tuple(item for item in value["set"] if item.strip()),
        mode=mode,
        publish_rate=value["publish_rate"] or None,
        control_period=value["control_period"] or None,
        record=record,
        watchdog_timeout=value["watchdog.timeout"],
        watchdog_action=action,
        watchdog_ramp_rate=value["watchdog.ramp_rate"],
        foxglove_port=value["foxglove_port"],
        foxglove_host=value["foxglove_host"].strip() or "127.0.0.1",
    )


def load_config(settings: NodeSettings) -> cfg.Config:
    return cfg.load(settings.config_path, list(settings.overrides))
