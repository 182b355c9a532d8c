"""Message types and the conversion of an :class:`Outputs` sample into messages.

Everything goes through a rosbags ``Typestore`` (pure Python, no ROS install): it knows the
stock ROS 2 types, and the drill_sim_msgs types are added from the very .msg files the ROS
interface package builds from, so the bag's embedded schemas and a colcon-built
``drill_sim_msgs`` can never disagree.
"""

from __future__ import annotations

from collections.abc import Callable, Collection
from dataclasses import dataclass
from functools import cache, lru_cache
from typing import Any

import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from drill_sim.outputs import FIELD_DTYPES, SCALAR_FIELDS, STATION_FIELDS, Outputs

from . import topics as t
from .resources import msg_dir, srv_dir

#: Newest store first; the PyPI ROS wheels (rclpy 9, std_msgs 5.5) are ROS 2 Kilted.
_STORE_PREFERENCE = ("ROS2_KILTED", "ROS2_JAZZY", "ROS2_HUMBLE")
CUSTOM_PACKAGE = "drill_sim_msgs"


def _stock_store() -> Typestore:
    for name in _STORE_PREFERENCE:
        store = getattr(Stores, name, None)
        if store is not None:
            return get_typestore(store)
    return get_typestore(Stores.LATEST)


@lru_cache(maxsize=1)
def typestore() -> Typestore:
    """The shared typestore: stock ROS 2 types plus every ``msg_defs/msg/*.msg``."""
    store = _stock_store()
    types: dict[str, Any] = {}
    for path in sorted(msg_dir().glob("*.msg")):
        name = f"{CUSTOM_PACKAGE}/msg/{path.stem}"
        types.update(get_types_from_msg(path.read_text(encoding="utf-8"), name))
    store.register(types)
    return store


def seconds_to_ns(time_s: float) -> int:
    """Simulated seconds to integer nanoseconds (rounded, so 0.1 s is exactly 100_000_000)."""
    return int(round(float(time_s) * 1e9))


def header(time_ns: int, frame_id: str = "") -> Any:
    """``std_msgs/Header`` stamped with simulated time."""
    store = typestore()
    sec, nanosec = divmod(int(time_ns), 1_000_000_000)
    stamp = store.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)
    return store.types["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)


def float64_msg(value: float) -> Any:
    """``std_msgs/Float64``."""
    return typestore().types[t.FLOAT64](data=float(value))


def string_msg(text: str) -> Any:
    """``std_msgs/String``."""
    return typestore().types[t.STRING](data=text)


def diagnostics_msg(time_ns: int, name: str, level: int, message: str, values: dict[str, str]) -> Any:
    """``diagnostic_msgs/DiagnosticArray`` with one status (the node's health)."""
    types = typestore().types
    key_value = types["diagnostic_msgs/msg/KeyValue"]
    status = types["diagnostic_msgs/msg/DiagnosticStatus"](
        level=int(level), name=name, message=message, hardware_id="drill_sim",
        values=[key_value(key=k, value=v) for k, v in values.items()],
    )
    return types[t.DIAGNOSTIC_ARRAY](header=header(time_ns), status=[status])


#: How a field's value becomes a message field (numpy scalars and enums to plain Python).
_TO_MESSAGE = {np.float64: float, np.uint8: int, np.bool_: bool}
_CASTS = tuple((name, _TO_MESSAGE[FIELD_DTYPES[name]]) for name in SCALAR_FIELDS)


def drill_state_fields(out: Outputs) -> dict[str, Any]:
    """The ``DrillState`` fields of a sample but the header: one mapping for rosbags and rclpy."""
    return {name: cast(getattr(out, name)) for name, cast in _CASTS}


def lateral_station_fields(out: Outputs) -> list[dict[str, float]]:
    """The ``LateralStation`` fields of each sensor station of a sample."""
    columns = [np.asarray(getattr(out.lateral, name), dtype=np.float64).ravel() for name in STATION_FIELDS]
    return [dict(zip(STATION_FIELDS, map(float, values))) for values in zip(*columns, strict=True)]


def drill_state_msg(out: Outputs) -> Any:
    """``drill_sim_msgs/DrillState``: every scalar of the sample."""
    return typestore().types[t.DRILL_STATE](header=header(seconds_to_ns(out.time)), **drill_state_fields(out))


def wrench_msg(out: Outputs) -> Any:
    """``geometry_msgs/WrenchStamped`` of the bit on the rock (convention in :mod:`.topics`)."""
    types = typestore().types
    vec = types["geometry_msgs/msg/Vector3"]
    return types[t.WRENCH_STAMPED](
        header=header(seconds_to_ns(out.time), t.WRENCH_FRAME_ID),
        wrench=types["geometry_msgs/msg/Wrench"](
            force=vec(x=0.0, y=0.0, z=float(out.wob)),
            torque=vec(x=0.0, y=0.0, z=float(out.tob)),
        ),
    )


def lateral_state_msg(out: Outputs) -> Any:
    """``drill_sim_msgs/LateralState``: one ``LateralStation`` per sensor station."""
    types = typestore().types
    stations = [types[t.LATERAL_STATION](**fields) for fields in lateral_station_fields(out)]
    return types[t.LATERAL_STATE](header=header(seconds_to_ns(out.time)), stations=stations)


#: How each output topic's message is made from a sample, by relative topic name.
OUTPUT_MESSAGES: dict[str, Callable[[Outputs], Any]] = {
    t.DRILL_STATE_TOPIC.name: drill_state_msg,
    t.BIT_RPM.name: lambda out: float64_msg(out.bit_rpm),
    t.BIT_WOB.name: lambda out: float64_msg(out.wob),
    t.BIT_TOB.name: lambda out: float64_msg(out.tob),
    t.TOP_DRIVE_SPEED.name: lambda out: float64_msg(out.top_drive_speed),
    t.TOP_DRIVE_TORQUE.name: lambda out: float64_msg(out.motor_torque),
    t.HOOK_LOAD.name: lambda out: float64_msg(out.hook_load),
    t.BIT_WRENCH.name: wrench_msg,
    t.LATERAL_STATE_TOPIC.name: lateral_state_msg,
}


def outputs_to_messages(out: Outputs) -> dict[str, Any]:
    """All output-topic messages for one sample, keyed by relative topic name."""
    return {name: make(out) for name, make in OUTPUT_MESSAGES.items()}


def encode_outputs(out: Outputs, names: Collection[str] | None = None) -> list[tuple[str, bytes]]:
    """``(relative topic name, CDR bytes)`` of one sample on every output topic, or on ``names`` only.

    The one serialisation of a sample: the recorder writes these bytes, the live server sends
    them (only for the topics somebody subscribed to).
    """
    wanted = OUTPUT_MESSAGES if names is None else [name for name in OUTPUT_MESSAGES if name in names]
    return [(name, serialize(OUTPUT_MESSAGES[name](out), t.topic(name).msgtype)) for name in wanted]


def serialize(msg: Any, msgtype: str) -> bytes:
    """CDR bytes (little-endian, with encapsulation header) as rosbag2 stores them."""
    return bytes(typestore().serialize_cdr(msg, msgtype))


def deserialize(data: bytes | memoryview, msgtype: str) -> Any:
    """Inverse of :func:`serialize`."""
    return typestore().deserialize_cdr(data, msgtype)


@cache
def schema_text(msgtype: str) -> str:
    """The ``ros2msg`` schema of a type: its definition followed by every type it uses.

    This is what rosbag2 writes into an MCAP ``Schema`` record and what Foxglove parses (from
    a bag or from a live WebSocket channel) to decode CDR without a ROS install.
    """
    text, _ = typestore().generate_msgdef(msgtype, ros_version=2)
    return text


# ------------------------------------------------------------------ services

#: Stock services the node offers. rosbags knows no service types, so the definition of
#: ``std_srvs/srv/Trigger`` (unchanged since ROS 2 Ardent) is given here.
_STOCK_SERVICES = {"std_srvs/srv/Trigger": "---\nbool success\nstring message\n"}


@dataclass(frozen=True)
class ServiceType:
    """A ROS 2 service type and its request/response message types.

    ``request``/``response`` are the names in the typestore (rosbags files every type under
    ``pkg/msg/``); ``request_schema_name``/``response_schema_name`` are the ROS 2 names
    (``pkg/srv/Name_Request``) that Foxglove is shown.
    """

    name: str
    request: str
    response: str

    @property
    def request_schema_name(self) -> str:
        return self.request.replace("/msg/", "/srv/", 1)

    @property
    def response_schema_name(self) -> str:
        return self.response.replace("/msg/", "/srv/", 1)


def _split_srv(text: str, name: str) -> tuple[str, str]:
    lines = text.splitlines()
    separators = [i for i, line in enumerate(lines) if line.strip() == "---"]
    if len(separators) != 1:
        raise ValueError(f"{name}: a .srv definition has exactly one '---' line, found {len(separators)}")
    i = separators[0]
    return "\n".join(lines[:i]) + "\n", "\n".join(lines[i + 1:]) + "\n"


@cache
def service_type(name: str) -> ServiceType:
    """Register a service's request and response types in :func:`typestore` (once) and name them.

    ``name`` is ``std_srvs/srv/Trigger`` or one of ``drill_sim_msgs/srv/*`` (``msg_defs/srv``).
    """
    package, kind, stem = name.split("/")
    if kind != "srv":
        raise ValueError(f"{name!r} is not a service type (pkg/srv/Name)")
    if name in _STOCK_SERVICES:
        text = _STOCK_SERVICES[name]
    elif package == CUSTOM_PACKAGE:
        text = (srv_dir() / f"{stem}.srv").read_text(encoding="utf-8")
    else:
        raise ValueError(f"unknown service type {name!r}")
    request_text, response_text = _split_srv(text, name)
    service = ServiceType(name, f"{package}/msg/{stem}_Request", f"{package}/msg/{stem}_Response")
    types: dict[str, Any] = {}
    types.update(get_types_from_msg(request_text, service.request))
    types.update(get_types_from_msg(response_text, service.response))
    typestore().register(types)
    return service
