"""Turn a recording into numpy arrays, one :class:`TopicSeries` per topic.

Analysis and tests want columns, not messages: ``read_bag(p)['drill/state']['wob']`` is the
WOB history and ``.time`` its simulated time. Decoding uses the schemas embedded in the bag
(rosbags ``AnyReader``), so old recordings stay readable when the .msg files change.
Every failure is a one-line :class:`~drill_sim.io.errors.BagError`.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader

from drill_sim.outputs import FIELD_DTYPES, SCALAR_FIELDS, STATION_FIELDS

from . import topics as t
from .bagmeta import bag_paths
from .errors import BagError

_FLOAT64_CDR = np.dtype([("encapsulation", "<u4"), ("data", "<f8")])  # packed, 12 bytes
_CDR_LE = 0x00000100  # bytes 00 01 00 00: CDR little-endian, no options


@dataclass
class TopicSeries:
    """One topic's samples: ``time`` [s] (simulated log time) and one array per field.

    Float64 topics have the field ``data`` (also as :attr:`value`); ``lateral/state`` fields
    are shaped ``(n_samples, n_stations)`` (NaN-padded if the station count changed).
    """

    topic: str  # fully-qualified name as in the bag
    msgtype: str
    time_ns: np.ndarray  # int64
    fields: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def time(self) -> np.ndarray:
        return self.time_ns.astype(np.float64) * 1e-9

    @property
    def value(self) -> np.ndarray:
        """The ``data`` field (Float64 / String topics)."""
        return self.fields["data"]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.fields[name]

    def __len__(self) -> int:
        return len(self.time_ns)


def resolve_bag(path: str | os.PathLike[str]) -> Path:
    """The path to hand to rosbags: a bag directory with metadata.yaml, or an .mcap file.

    Accepts the bag directory, the MCAP file inside it, or the ``--out`` path the recording
    was asked for (``runs/x.mcap`` recorded into ``runs/x/``).
    """
    p = Path(path)
    if not p.exists():
        alt = bag_paths(p).directory
        if p.suffix == ".mcap" and alt.is_dir():
            p = alt
        else:
            raise BagError(f"{p}: no such recording")
    if p.is_dir():
        if (p / "metadata.yaml").is_file():
            return p
        mcaps = sorted(p.glob("*.mcap"))
        if len(mcaps) == 1:
            return mcaps[0]
        if not mcaps:
            raise BagError(f"{p}: not a recording (no metadata.yaml and no .mcap file)")
        raise BagError(f"{p}: no metadata.yaml and {len(mcaps)} .mcap files; pass one")
    if p.suffix != ".mcap":
        raise BagError(f"{p}: not an .mcap file or bag directory")
    if p.stat().st_size == 0:
        raise BagError(f"{p}: empty file")
    return p


def _truncated_hint(p: Path) -> str:
    return f"python -m drill_sim.io.recover {p}"


#: ``progress(done, total)``: messages read so far and in all (called every few thousand).
Progress = Callable[[int, int], None]
_PROGRESS_EVERY = 5000


def read_bag(
    path: str | os.PathLike[str], topics: Iterable[str] | None = None,
    progress: Progress | None = None,
) -> dict[str, TopicSeries]:
    """Read a recording into arrays, keyed by relative topic name (``'drill/state'``).

    ``topics`` (relative or qualified names) limits what is read; a requested topic that is
    absent, or whose type this reader cannot tabulate, is a :class:`BagError`. Without it, all
    topics of known types are read and others are skipped. ``progress`` (optional) is told
    how many messages have been read, for a progress bar on long reads.
    """
    p = resolve_bag(path)
    wanted = None if topics is None else {name.strip("/") for name in topics}
    try:
        reader = AnyReader([p])
        reader.open()
    except BagError:
        raise
    except Exception as exc:  # rosbags raises several types; all mean "cannot open"
        text = " ".join(str(exc).split()) or type(exc).__name__
        if p.is_file() or "footer" in text.lower() or "magic" in text.lower():
            raise BagError(
                f"{p}: unreadable or truncated recording ({text}); try `{_truncated_hint(p)}`"
            ) from None
        raise BagError(f"{p}: cannot open recording ({text})") from None
    try:
        return _read_open(reader, p, wanted, progress)
    finally:
        reader.close()


def _read_open(
    reader: AnyReader, p: Path, wanted: set[str] | None, progress: Progress | None = None
) -> dict[str, TopicSeries]:
    if not reader.connections:
        raise BagError(f"{p}: recording holds no topics")
    conns = []
    for conn in reader.connections:
        name = conn.topic.strip("/")
        if wanted is not None and name not in wanted:
            continue
        if conn.msgtype not in _CONVERTERS:
            if wanted is not None:
                raise BagError(f"{p}: topic {conn.topic} has unknown type {conn.msgtype}")
            continue
        conns.append(conn)
    if wanted is not None:
        missing = wanted - {c.topic.strip("/") for c in conns}
        if missing:
            raise BagError(f"{p}: topics not in recording: {', '.join(sorted(missing))}")
    if not conns:  # (rosbags reads every connection when given none)
        types = ", ".join(sorted({c.msgtype for c in reader.connections}))
        raise BagError(f"{p}: no topic of a type this reader knows (found {types})")
    raw: dict[str, tuple[Any, list[int], list[bytes]]] = {}
    for conn in conns:
        raw.setdefault(conn.topic.strip("/"), (conn, [], []))
    total = sum(int(getattr(c, "msgcount", 0) or 0) for c in conns)
    done = 0
    try:
        for conn, timestamp, data in reader.messages(connections=conns):
            _, times, blobs = raw[conn.topic.strip("/")]
            times.append(timestamp)
            blobs.append(bytes(data))
            done += 1
            if progress is not None and done % _PROGRESS_EVERY == 0:
                progress(done, max(total, done))
        if progress is not None:
            progress(done, max(total, done))
    except Exception as exc:
        text = " ".join(str(exc).split()) or type(exc).__name__
        raise BagError(f"{p}: truncated or corrupt recording ({text})") from None
    if wanted is None and not any(times for _, times, _ in raw.values()):
        raise BagError(f"{p}: recording holds no messages")
    out: dict[str, TopicSeries] = {}
    for name, (conn, times, blobs) in raw.items():
        order = np.argsort(np.asarray(times, dtype=np.int64), kind="stable")
        times_sorted = np.asarray(times, dtype=np.int64)[order]
        blobs_sorted = [blobs[i] for i in order]
        try:
            fields = _CONVERTERS[conn.msgtype](reader, conn.msgtype, blobs_sorted)
        except BagError:
            raise
        except Exception as exc:
            raise BagError(
                f"{p}: cannot decode {conn.topic} as {conn.msgtype} ({exc})"
            ) from None
        out[name] = TopicSeries(conn.topic, conn.msgtype, times_sorted, fields)
    return out


def read_config(path: str | os.PathLike[str]) -> str:
    """The resolved configuration YAML recorded on ``drill_sim/config`` (the first one)."""
    series = read_bag(path, [t.CONFIG.name])[t.CONFIG.name]
    if not len(series):
        raise BagError(f"{path}: no configuration recorded")
    return str(series.value[0])


# -- converters: raw CDR blobs of one topic -> field arrays ------------------------------


def _decode(reader: AnyReader, msgtype: str, blobs: list[bytes]) -> list[Any]:
    return [reader.deserialize(b, msgtype) for b in blobs]


def _float64(reader: AnyReader, msgtype: str, blobs: list[bytes]) -> dict[str, np.ndarray]:
    if all(len(b) == _FLOAT64_CDR.itemsize for b in blobs):
        rec = np.frombuffer(b"".join(blobs), dtype=_FLOAT64_CDR)
        if np.all(rec["encapsulation"] == _CDR_LE):
            return {"data": rec["data"].copy()}
    return {"data": np.array([m.data for m in _decode(reader, msgtype, blobs)], dtype=float)}


def _string(reader: AnyReader, msgtype: str, blobs: list[bytes]) -> dict[str, np.ndarray]:
    return {"data": np.array([m.data for m in _decode(reader, msgtype, blobs)], dtype=object)}


def _drill_state(reader: AnyReader, msgtype: str, blobs: list[bytes]) -> dict[str, np.ndarray]:
    msgs = _decode(reader, msgtype, blobs)
    fields = {f: np.array([getattr(m, f) for m in msgs], dtype=FIELD_DTYPES[f]) for f in SCALAR_FIELDS}
    fields["stamp_ns"] = _stamps(msgs)
    return fields


def _lateral_state(reader: AnyReader, msgtype: str, blobs: list[bytes]) -> dict[str, np.ndarray]:
    msgs = _decode(reader, msgtype, blobs)
    n_st = max((len(m.stations) for m in msgs), default=0)
    fields = {f: np.full((len(msgs), n_st), np.nan) for f in STATION_FIELDS}
    for i, m in enumerate(msgs):
        for j, st in enumerate(m.stations):
            for f in STATION_FIELDS:
                fields[f][i, j] = getattr(st, f)
    fields["stamp_ns"] = _stamps(msgs)
    return fields


def _wrench(reader: AnyReader, msgtype: str, blobs: list[bytes]) -> dict[str, np.ndarray]:
    msgs = _decode(reader, msgtype, blobs)
    fields = {
        f"{kind}_{axis}": np.array(
            [getattr(getattr(m.wrench, kind), axis) for m in msgs], dtype=np.float64
        )
        for kind in ("force", "torque")
        for axis in "xyz"
    }
    fields["stamp_ns"] = _stamps(msgs)
    return fields


def _stamps(msgs: list[Any]) -> np.ndarray:
    return np.array(
        [m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for m in msgs],
        dtype=np.int64,
    )


_CONVERTERS = {
    t.FLOAT64: _float64,
    t.STRING: _string,
    t.DRILL_STATE: _drill_state,
    t.LATERAL_STATE: _lateral_state,
    t.WRENCH_STAMPED: _wrench,
}
