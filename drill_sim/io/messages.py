"""Message types and the conversion of an :class:`Outputs` sample into messages.

Everything goes through a rosbags ``Typestore`` (pure Python, no ROS install): it knows the
stock ROS 2 types, and the drill_sim_msgs types are added from the very .msg files the ROS
interface package builds from, so the bag's embedded schemas and a colcon-built
``drill_sim_msgs`` can never disagree.

The recorder's hot path builds no message objects: :func:`serialize_samples` writes the CDR
of every output topic of a whole batch of :class:`Outputs` at once, as numpy record arrays
(a few µs a sample, against about 190 µs for building rosbags messages and calling
``serialize_cdr``). Every output message has a fixed layout once the station count is known
(constant frame ids, float64/uint8/bool fields, one sequence of fixed-size structs), so a
layout is a numpy structured dtype with CDR's alignment padding at its offsets; the result is
byte-identical to :func:`serialize` of :func:`outputs_to_messages` (a test holds them to it
over random samples), and :func:`outputs_to_messages` stays the definition of what each
topic carries.
"""

from __future__ import annotations

import itertools
import math
import operator
import struct
from collections.abc import Callable, Collection, Sequence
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


@cache
def schema(msgtype: str) -> tuple[bytes, str]:
    """The ``ros2msg`` schema text and the RIHS01 type hash of ``msgtype``, as ``ros2 bag record`` stores them."""
    return schema_text(msgtype).encode(), typestore().hash_rihs01(msgtype)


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


def _float64_of(field: str) -> Callable[[Outputs], Any]:
    """The ``std_msgs/Float64`` of one :class:`Outputs` field."""
    return lambda out: float64_msg(getattr(out, field))


#: How each output topic's message is made from a sample, by relative topic name (order of ``OUTPUT_TOPICS``).
OUTPUT_MESSAGES: dict[str, Callable[[Outputs], Any]] = {
    t.DRILL_STATE_TOPIC.name: drill_state_msg,
    **{name: _float64_of(field) for name, field in FLOAT64_FIELDS.items()},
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


# -- fixed-layout CDR, many samples at once --------------------------------------------------

#: numpy dtype of the primitive fields of :data:`FIELD_DTYPES` in CDR (little-endian)
_CDR_DTYPE = {np.float64: "<f8", np.uint8: "u1", np.bool_: "?"}
_ENCAPSULATION_BYTES = b"\x00\x01\x00\x00"  # CDR little-endian, no options
_ENCAPSULATION = np.frombuffer(_ENCAPSULATION_BYTES, dtype="V4")[0]


class _Layout:
    """The numpy record of one fixed-layout CDR message: named fields at CDR's offsets.

    CDR aligns each primitive to its own size, counted from the start of the body (after the
    4-byte encapsulation header); the gaps are padding, zero in a zeroed array, as
    ``serialize_cdr`` writes them.
    """

    def __init__(self) -> None:
        self.names: list[str] = ["encapsulation"]
        self.formats: list[Any] = ["V4"]
        self.offsets: list[int] = [0]
        self.offset = 0  # within the body

    def add(self, name: str, dtype: str, shape: tuple[int, ...] = (), align: int | None = None) -> _Layout:
        base = np.dtype(dtype)
        count = int(np.prod(shape)) if shape else 1
        if count:  # an empty sequence's elements are not there to be aligned
            self.offset += -self.offset % (align or base.itemsize)
        self.names.append(name)
        self.formats.append(np.dtype((base, shape)) if shape else base)
        self.offsets.append(4 + self.offset)
        self.offset += base.itemsize * count
        return self

    def header(self, frame_id: bytes) -> _Layout:
        """``std_msgs/Header``: stamp (int32 sec, uint32 nanosec), then the string (uint32 length with NUL, bytes, NUL)."""
        return (self.add("sec", "<i4").add("nanosec", "<u4").add("frame_length", "<u4")
                .add("frame_id", f"V{len(frame_id) + 1}", align=1))

    def dtype(self) -> np.dtype:
        return np.dtype({"names": self.names, "formats": self.formats, "offsets": self.offsets,
                         "itemsize": 4 + self.offset})


def _drill_state_layout() -> _Layout:
    layout = _Layout().header(b"")
    for name in SCALAR_FIELDS:  # the fields after the header, in DrillState.msg order (a test checks it)
        layout.add(name, _CDR_DTYPE[FIELD_DTYPES[name]])
    return layout


_WRENCH_FRAME = t.WRENCH_FRAME_ID.encode()
_DRILL_STATE = _drill_state_layout().dtype()
_FLOAT64 = _Layout().add("data", "<f8").dtype()
_WRENCH = _Layout().header(_WRENCH_FRAME).add("wrench", "<f8", (6,)).dtype()  # force x y z, torque x y z
_SCALAR_INDEX = {name: i for i, name in enumerate(SCALAR_FIELDS)}
_TIME_AND_SCALARS = operator.attrgetter("time", *SCALAR_FIELDS)
_SCALARS = operator.attrgetter(*SCALAR_FIELDS)
_STATION_COLUMNS = operator.attrgetter(*STATION_FIELDS)
_INT32 = (-(2**31), 2**31 - 1)
_F8 = np.dtype("<f8")


@lru_cache(maxsize=8)
def _lateral(stations: int) -> np.dtype:
    """``LateralState`` with ``stations`` ``LateralStation`` (five float64 each)."""
    return _Layout().header(b"").add("count", "<u4").add("stations", "<f8", (stations, len(STATION_FIELDS))).dtype()


def _f8_bytes(values: Any) -> bytes:
    if type(values) is np.ndarray and values.dtype == _F8:
        return values.tobytes()
    return np.asarray(values, dtype=_F8).ravel().tobytes()


def _stations(samples: Sequence[Outputs]) -> np.ndarray:
    """``(samples, stations, 5)`` float64: each sample's stations, one after the other, fields in order."""
    pieces = [_f8_bytes(column) for o in samples for column in _STATION_COLUMNS(o.lateral)]
    size = len(pieces[0]) if pieces else 0
    if any(len(piece) != size for piece in pieces):
        raise ValueError("every lateral field of every sample needs one value per station, the same stations throughout")
    flat = np.frombuffer(b"".join(pieces), dtype=_F8)
    return flat.reshape(len(samples), len(STATION_FIELDS), size // 8).transpose(0, 2, 1)


def _records(dtype: np.dtype, sec: np.ndarray, nanosec: np.ndarray, frame_id: bytes = b"") -> np.ndarray:
    records = np.zeros(sec.size, dtype)
    records["encapsulation"] = _ENCAPSULATION
    if "sec" in (dtype.names or ()):
        records["sec"], records["nanosec"] = sec, nanosec
        records["frame_length"] = len(frame_id) + 1
        records["frame_id"] = np.frombuffer(frame_id + b"\x00", dtype=f"V{len(frame_id) + 1}")[0]
    return records


def serialize_samples(samples: Sequence[Outputs]) -> tuple[np.ndarray, list[tuple[str, np.ndarray]]]:
    """The CDR of every output topic for each of ``samples``, built with numpy in one pass.

    Returns the log times [ns] (int64, one per sample) and, by relative topic name in the order
    of ``OUTPUT_TOPICS``, a ``(samples, bytes)`` uint8 matrix whose row ``i`` is byte for byte
    ``serialize(outputs_to_messages(samples[i])[name], msgtype)``. The samples must all have
    the same number of stations (a run's do). A stamp beyond int32 seconds or a ``regime``
    that is no uint8 raises ValueError (rosbags refuses both too).
    """
    n = len(samples)
    rows = np.fromiter(itertools.chain.from_iterable(map(_TIME_AND_SCALARS, samples)), np.float64,
                       n * (1 + len(SCALAR_FIELDS))).reshape(n, 1 + len(SCALAR_FIELDS))
    scaled = rows[:, 0] * 1e9  # seconds_to_ns, vectorised: the same product, rounded half to even like round()
    if n and not (np.isfinite(scaled).all() and np.abs(scaled).max() < 2.0**63):
        raise ValueError("a sample time is not a finite number of seconds within int64 nanoseconds")
    times = np.rint(scaled).astype(np.int64)
    sec, nanosec = np.divmod(times, 1_000_000_000)
    if n and (sec.min() < _INT32[0] or sec.max() > _INT32[1]):
        raise ValueError(f"a stamp of {sec.min() if sec.min() < _INT32[0] else sec.max()} s does not fit "
                         "the int32 seconds of builtin_interfaces/Time")
    scalars = rows[:, 1:]
    regime = scalars[:, _SCALAR_INDEX["regime"]]
    if ((regime < 0) | (regime > 255) | (regime != np.floor(regime))).any():
        raise ValueError("regime must be an integer in [0, 255] (uint8)")
    stations = _stations(samples)

    def column(name: str) -> np.ndarray:
        return scalars[:, _SCALAR_INDEX[name]]

    state = _records(_DRILL_STATE, sec, nanosec)
    for name in SCALAR_FIELDS:
        state[name] = column(name)
    encoded = [(t.DRILL_STATE_TOPIC.name, state)]
    for name, field_name in FLOAT64_FIELDS.items():
        value = _records(_FLOAT64, sec, nanosec)
        value["data"] = column(field_name)
        encoded.append((name, value))
    wrench = _records(_WRENCH, sec, nanosec, _WRENCH_FRAME)
    wrench["wrench"][:, 2], wrench["wrench"][:, 5] = column("wob"), column("tob")
    encoded.append((t.BIT_WRENCH.name, wrench))
    lateral = _records(_lateral(stations.shape[1]), sec, nanosec)
    lateral["count"], lateral["stations"] = stations.shape[1], stations
    encoded.append((t.LATERAL_STATE_TOPIC.name, lateral))
    return times, [(name, records.view(np.uint8).reshape(n, records.dtype.itemsize)) for name, records in encoded]


_FLOAT64_STRUCT = struct.Struct("<4sd")  # _FLOAT64 as a struct, for one message at a time


_CLOCK_STRUCT = struct.Struct("<4siI")  # rosgraph_msgs/Clock: builtin_interfaces/Time (int32 sec, uint32 nanosec)


def clock_cdr(time_s: float) -> bytes:
    """The CDR of ``rosgraph_msgs/Clock`` at ``time_s`` (stamped as every output sample is)."""
    return _CLOCK_STRUCT.pack(_ENCAPSULATION_BYTES, *_stamp(time_s))


def float64_cdr(value: float) -> bytes:
    """The CDR of ``std_msgs/Float64`` (``serialize(float64_msg(value), FLOAT64)``, 100x faster: commands of a ramp)."""
    return _FLOAT64_STRUCT.pack(_ENCAPSULATION_BYTES, float(value))


def _struct_of(dtype: np.dtype, up_to: str | None = None) -> struct.Struct:
    """The :class:`struct.Struct` that packs a record of ``dtype`` (fields before ``up_to`` only), padding as zeros.

    One sample at a time, ``struct`` packs a layout in about a microsecond where filling a
    numpy record costs tens: the live node publishes every sample on its own.
    """
    fields = sorted(((offset, name, fmt) for name, (fmt, offset, *_) in (dtype.fields or {}).items()),
                    key=operator.itemgetter(0))
    codes, at = ["<"], 0
    for offset, name, fmt in fields:
        codes.append(f"{offset - at}x" if offset > at else "")  # CDR's alignment padding
        if name == up_to:
            return struct.Struct("".join(codes))
        base = fmt.base
        count = int(np.prod(fmt.shape)) if fmt.shape else 1
        codes.append(f"{base.itemsize}s" if base.kind == "V" else f"{count}{base.char}")
        at = offset + fmt.itemsize
    codes.append(f"{dtype.itemsize - at}x" if dtype.itemsize > at else "")
    return struct.Struct("".join(codes))


_DRILL_STATE_STRUCT = _struct_of(_DRILL_STATE)
_WRENCH_STRUCT = _struct_of(_WRENCH)
_REGIME_INDEX = SCALAR_FIELDS.index("regime")


@lru_cache(maxsize=8)
def _lateral_prefix(stations: int) -> struct.Struct:
    """``LateralState`` up to its stations (header, count, alignment): the stations follow as float64 bytes."""
    return _struct_of(_lateral(stations), up_to="stations")


def _stamp(time_s: float) -> tuple[int, int]:
    """(sec, nanosec) of a sample time, refused as :func:`serialize_samples` refuses it."""
    scaled = float(time_s) * 1e9
    if not (math.isfinite(scaled) and abs(scaled) < 2.0**63):
        raise ValueError("a sample time is not a finite number of seconds within int64 nanoseconds")
    sec, nanosec = divmod(round(scaled), 1_000_000_000)
    if not _INT32[0] <= sec <= _INT32[1]:
        raise ValueError(f"a stamp of {sec} s does not fit the int32 seconds of builtin_interfaces/Time")
    return sec, nanosec


def serialize_outputs(out: Outputs) -> list[tuple[str, bytes]]:
    """The CDR of every output topic of one sample, by relative topic name, in ``OUTPUT_TOPICS`` order.

    Byte for byte :func:`serialize_samples` of ``[out]`` (a test holds them to it), packed with
    ``struct`` (about 15 µs a sample against about 65 µs for the numpy records of one): the
    live node encodes each sample as it publishes it.
    """
    sec, nanosec = _stamp(out.time)
    scalars = list(_SCALARS(out))
    regime = scalars[_REGIME_INDEX]
    if not (0 <= regime <= 255 and float(regime).is_integer()):
        raise ValueError("regime must be an integer in [0, 255] (uint8)")
    scalars[_REGIME_INDEX] = int(regime)
    columns = [_f8_bytes(column) for column in _STATION_COLUMNS(out.lateral)]
    size = len(columns[0])
    if any(len(column) != size for column in columns):
        raise ValueError("every lateral field of every sample needs one value per station, the same stations throughout")
    stations = size // 8
    values = np.frombuffer(b"".join(columns), dtype=_F8).reshape(len(columns), stations).T
    encoded = [(t.DRILL_STATE_TOPIC.name, _DRILL_STATE_STRUCT.pack(_ENCAPSULATION_BYTES, sec, nanosec, 1, b"\x00",
                                                                    *scalars))]
    encoded += [(name, float64_cdr(getattr(out, field_name))) for name, field_name in FLOAT64_FIELDS.items()]
    encoded.append((t.BIT_WRENCH.name, _WRENCH_STRUCT.pack(_ENCAPSULATION_BYTES, sec, nanosec, len(_WRENCH_FRAME) + 1,
                                                           _WRENCH_FRAME + b"\x00", 0.0, 0.0, out.wob, 0.0, 0.0,
                                                           out.tob)))
    prefix = _lateral_prefix(stations).pack(_ENCAPSULATION_BYTES, sec, nanosec, 1, b"\x00", stations)
    encoded.append((t.LATERAL_STATE_TOPIC.name, prefix + values.tobytes()))  # station by station (C order of the view)
    return encoded
