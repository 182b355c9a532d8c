"""Message types and the conversion of an :class:`Outputs` sample into messages.

Everything goes through a rosbags ``Typestore`` (pure Python, no ROS install): it knows the
stock ROS 2 types, and the drill_sim_msgs types are added from the very .msg files the ROS
interface package builds from, so the bag's embedded schemas and a colcon-built
``drill_sim_msgs`` can never disagree.

The recorder's hot path does not build message objects: :func:`serialize_outputs` packs the
CDR of every output topic of a sample straight from the :class:`Outputs` with precompiled
:mod:`struct` layouts (about 10 µs a sample against about 190 µs for building rosbags messages
and calling ``serialize_cdr``). Every output message has a fixed layout once the station
count is known (constant frame ids, float64/uint8/bool fields, one sequence of fixed-size
structs), so a layout is a struct format with CDR's alignment padding written out; the
result is byte-identical to :func:`serialize` of :func:`outputs_to_messages` (a test holds
them to it over random samples), and :func:`outputs_to_messages` stays the definition of
what each topic carries.
"""

from __future__ import annotations

import operator
import struct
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


#: The ``std_msgs/Float64`` output topics and the :class:`Outputs` field each carries.
FLOAT64_FIELDS: dict[str, str] = {
    t.BIT_RPM.name: "bit_rpm",
    t.BIT_WOB.name: "wob",
    t.BIT_TOB.name: "tob",
    t.TOP_DRIVE_SPEED.name: "top_drive_speed",
    t.TOP_DRIVE_TORQUE.name: "motor_torque",
    t.HOOK_LOAD.name: "hook_load",
}


def outputs_to_messages(out: Outputs) -> dict[str, Any]:
    """All output-topic messages for one sample, keyed by relative topic name (order of ``OUTPUT_TOPICS``)."""
    return {
        t.DRILL_STATE_TOPIC.name: drill_state_msg(out),
        **{name: float64_msg(getattr(out, field)) for name, field in FLOAT64_FIELDS.items()},
        t.BIT_WRENCH.name: wrench_msg(out),
        t.LATERAL_STATE_TOPIC.name: lateral_state_msg(out),
    }


def serialize(msg: Any, msgtype: str) -> bytes:
    """CDR bytes (little-endian, with encapsulation header) as rosbag2 stores them."""
    return bytes(typestore().serialize_cdr(msg, msgtype))


def deserialize(data: bytes | memoryview, msgtype: str) -> Any:
    """Inverse of :func:`serialize`."""
    return typestore().deserialize_cdr(data, msgtype)


# -- fixed-layout CDR ------------------------------------------------------------------------

_ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR little-endian, no options: what serialize_cdr writes first
#: struct codes of the primitive fields of :data:`FIELD_DTYPES`
_CODE = {np.float64: "d", np.uint8: "B", np.bool_: "?"}


class _Layout:
    """A struct format for one fixed-layout CDR message, padding written out.

    CDR aligns each primitive to its own size, counted from the start of the body (after the
    4-byte encapsulation header), so the padding depends only on the field sequence.
    """

    def __init__(self) -> None:
        self.format = "<4s"  # the encapsulation header
        self.offset = 0

    def align(self, size: int) -> _Layout:
        pad = -self.offset % size
        if pad:
            self.format += f"{pad}x"
            self.offset += pad
        return self

    def add(self, code: str, count: int = 1) -> _Layout:
        size = struct.calcsize(code)
        self.align(size)
        self.format += f"{count}{code}"
        self.offset += size * count
        return self

    def header(self, frame_id: bytes) -> _Layout:
        """``std_msgs/Header``: stamp (int32 sec, uint32 nanosec), then the string (uint32 length with NUL, bytes, NUL)."""
        self.add("i").add("I").add("I")
        self.format += f"{len(frame_id) + 1}s"  # struct pads the bytes with the NUL
        self.offset += len(frame_id) + 1
        return self

    def compile(self) -> struct.Struct:
        return struct.Struct(self.format)


_WRENCH_FRAME = t.WRENCH_FRAME_ID.encode()
_FLOAT64 = _Layout().add("d").compile()
_DRILL_STATE_LAYOUT = _Layout().header(b"")
for _name in SCALAR_FIELDS:  # the fields after the header, in DrillState.msg order (a test checks it)
    _DRILL_STATE_LAYOUT.add(_CODE[FIELD_DTYPES[_name]])
_DRILL_STATE = _DRILL_STATE_LAYOUT.compile()
_WRENCH = _Layout().header(_WRENCH_FRAME).add("d", 6).compile()  # force x y z, torque x y z


@lru_cache(maxsize=8)
def _lateral_head(stations: int) -> struct.Struct:
    """``LateralState`` up to its stations: header, sequence length, the padding before the first float64."""
    layout = _Layout().header(b"").add("I")
    if stations:  # no element, no alignment: an empty sequence ends the message
        layout.align(8)
    return layout.compile()


_SCALARS = operator.attrgetter(*SCALAR_FIELDS)
_FLOAT64_VALUES = operator.attrgetter(*FLOAT64_FIELDS.values())
_STATION_COLUMNS = operator.attrgetter(*STATION_FIELDS)


def serialize_outputs(out: Outputs) -> list[tuple[str, bytes]]:
    """The CDR of every output topic of ``out``, by relative topic name (order of ``OUTPUT_TOPICS``).

    Byte-identical to ``serialize(outputs_to_messages(out)[name], msgtype)`` for each topic.
    """
    sec, nanosec = divmod(seconds_to_ns(out.time), 1_000_000_000)
    columns = np.array(_STATION_COLUMNS(out.lateral), dtype="<f8").reshape(len(STATION_FIELDS), -1)
    stations = columns.shape[1]
    pack = _FLOAT64.pack
    return [
        (t.DRILL_STATE_TOPIC.name, _DRILL_STATE.pack(_ENCAPSULATION, sec, nanosec, 1, b"", *_SCALARS(out))),
        *[(name, pack(_ENCAPSULATION, value)) for name, value in zip(FLOAT64_FIELDS, _FLOAT64_VALUES(out))],
        (t.BIT_WRENCH.name, _WRENCH.pack(_ENCAPSULATION, sec, nanosec, len(_WRENCH_FRAME) + 1, _WRENCH_FRAME,
                                         0.0, 0.0, out.wob, 0.0, 0.0, out.tob)),
        (t.LATERAL_STATE_TOPIC.name,  # station after station: the transpose of the columns
         _lateral_head(stations).pack(_ENCAPSULATION, sec, nanosec, 1, b"", stations) + columns.T.tobytes()),
    ]
