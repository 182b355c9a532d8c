"""Message types and the conversion of an :class:`Outputs` sample into messages.

Everything goes through a rosbags ``Typestore`` (pure Python, no ROS install): it knows the
stock ROS 2 types, and the drill_sim_msgs types are added from the very .msg files the ROS
interface package builds from, so the bag's embedded schemas and a colcon-built
``drill_sim_msgs`` can never disagree.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from drill_sim.outputs import FIELD_DTYPES, SCALAR_FIELDS, STATION_FIELDS, Outputs

from . import topics as t
from .resources import msg_dir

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


def outputs_to_messages(out: Outputs) -> dict[str, Any]:
    """All output-topic messages for one sample, keyed by relative topic name."""
    return {
        t.DRILL_STATE_TOPIC.name: drill_state_msg(out),
        t.BIT_RPM.name: float64_msg(out.bit_rpm),
        t.BIT_WOB.name: float64_msg(out.wob),
        t.BIT_TOB.name: float64_msg(out.tob),
        t.TOP_DRIVE_SPEED.name: float64_msg(out.top_drive_speed),
        t.TOP_DRIVE_TORQUE.name: float64_msg(out.motor_torque),
        t.HOOK_LOAD.name: float64_msg(out.hook_load),
        t.BIT_WRENCH.name: wrench_msg(out),
        t.LATERAL_STATE_TOPIC.name: lateral_state_msg(out),
    }


def serialize(msg: Any, msgtype: str) -> bytes:
    """CDR bytes (little-endian, with encapsulation header) as rosbag2 stores them."""
    return bytes(typestore().serialize_cdr(msg, msgtype))


def deserialize(data: bytes | memoryview, msgtype: str) -> Any:
    """Inverse of :func:`serialize`."""
    return typestore().deserialize_cdr(data, msgtype)
