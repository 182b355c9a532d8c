"""The MCAP writer behind :class:`~drill_sim.io.recorder.BagRecorder`: many samples in one call.

Why not ``mcap.writer.Writer``: per message it builds a ``Message`` dataclass, makes six small
writes into a ``BytesIO`` and a tuple for the message index, about 10 µs in a loop of its own
and several times that between the simulator's steps; a recording writes nine messages per
sample, 100 samples per simulated second. Here a message is one precompiled :mod:`struct` pack appended
to the open chunk (a ``bytearray``) and one to its channel's index: about 1 µs; and
:meth:`McapWriter.add_rows` writes many samples' messages as one numpy record array, so that a
recording can keep a second of samples and write them in one go (Python code interleaved
with the simulator's numba kernels runs several times slower than in a loop of its own).

Only the two records of the hot path are laid out here, from the MCAP specification
(https://mcap.dev/spec): *Message* (opcode 0x05: channel id u16, sequence u32, log time u64,
publish time u64, data) and *Message Index* (0x07: channel id u16, byte length u32 of the
(log time u64, offset u64) entries). Every other record (header, schema, channel, chunk, chunk
index, statistics, metadata, data end, summary offset, footer) is serialised by the record
classes of ``mcap.records``, the reference implementation, so the file is what
``mcap.writer.Writer`` writes: same profile, chunk compression (zstd/lz4/none) with the CRC of
the uncompressed records, message indexes after each chunk, a summary with schemas, channels,
statistics, chunk and metadata indexes and summary offsets, and a footer with the summary CRC.
Schemas and channels go into the chunk in progress, as mcap's writer puts them: the first
chunk (compressed) carries them, and a chunk with no message is not written.

Writes go straight to ``stream`` (``write`` and ``tell``; :class:`~drill_sim.io.recorder.BagRecorder`
hands an unbuffered file). A chunk and its message indexes are one ``write``, at
:meth:`McapWriter.flush`: when to close a chunk (time, :attr:`McapWriter.pending` bytes) is the
caller's policy.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Callable, Iterable, Sequence
from typing import Protocol

import numpy as np
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    McapRecord,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

MAGIC = b"\x89MCAP0\r\n"
#: opcode, record length, channel id, sequence, log time, publish time (then the data)
_MESSAGE_HEAD = struct.Struct("<BQHIQQ")
_MESSAGE_FIXED = 2 + 4 + 8 + 8  # bytes of a message record's body before its data
#: the same as a numpy record (for many messages at once)
_HEAD_DTYPE = np.dtype([("opcode", "u1"), ("length", "<u8"), ("channel", "<u2"), ("sequence", "<u4"),
                        ("log_time", "<u8"), ("publish_time", "<u8")])
#: opcode, record length, channel id, byte length of the entries (then the entries)
_INDEX_HEAD = struct.Struct("<BQHI")
_INDEX_ENTRY = struct.Struct("<QQ")  # log time, offset of the message record in the chunk
_FOOTER_CRC_HEAD = struct.Struct("<BQQQ")  # what the footer's CRC covers of the footer itself
COMPRESSIONS = ("zstd", "lz4", "")


class Stream(Protocol):
    """Where the file goes: every ``write`` whole (or an OSError), ``tell`` the offset."""

    def write(self, data: bytes) -> int: ...

    def tell(self) -> int: ...


def _compressor(compression: str) -> Callable[[bytes], bytes]:
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdCompressor().compress  # level 3, content size in the frame: as mcap writes
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.compress
    if compression == "":
        return bytes
    raise ValueError(f"unknown MCAP chunk compression {compression!r}; known: {COMPRESSIONS}")


def _record(*records: McapRecord) -> bytes:
    builder = RecordBuilder()
    for rec in records:
        rec.write(builder)
    return builder.end()


class McapWriter:
    """A chunked, indexed MCAP file written to ``stream`` (see the module docstring).

    ``compression`` is ``"zstd"``, ``"lz4"`` or ``""`` (none).
    """

    def __init__(self, stream: Stream, compression: str = "zstd") -> None:
        self._stream = stream
        self._compression = compression
        self._compress = _compressor(compression)
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._chunk = bytearray()  # the records of the chunk in progress
        self._index: dict[int, bytearray] = {}  # channel id -> (log time, offset) u64 pairs, little-endian
        self._chunk_start = self._chunk_end = 0  # log time span of the open chunk [ns]
        self._chunk_indexes: list[ChunkIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._counts: dict[int, int] = {}  # channel id -> messages in closed chunks (first-message order)
        self._start_time: int | None = None
        self._end_time = 0

    # -- file ------------------------------------------------------------------------------

    def start(self, profile: str, library: str) -> None:
        """The magic and the header record."""
        self._stream.write(MAGIC + _record(Header(profile=profile, library=library)))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema = Schema(id=len(self._schemas) + 1, data=data, encoding=encoding, name=name)
        self._chunk += _record(schema)
        self._schemas.append(schema)
        return schema.id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int, metadata: dict[str, str]) -> int:
        channel = Channel(id=len(self._channels) + 1, topic=topic, message_encoding=message_encoding,
                          metadata=dict(metadata), schema_id=schema_id)
        self._chunk += _record(channel)
        self._channels.append(channel)
        return channel.id

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """A metadata record, written at once (the chunk in progress stays open, as mcap's writer does)."""
        offset = self._stream.tell()
        record = _record(Metadata(name=name, metadata=data))
        self._stream.write(record)
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=len(record), name=name))

    # -- messages --------------------------------------------------------------------------

    def add_messages(self, log_time: int, messages: Sequence[tuple[int, bytes]]) -> None:
        """Messages ``(channel id, data)`` all at ``log_time`` [ns] (also their publish time)."""
        chunk, index, head, entry = self._chunk, self._index, _MESSAGE_HEAD.pack, _INDEX_ENTRY.pack
        first, before = not index, len(chunk)
        try:
            for channel_id, data in messages:
                offset = len(chunk)
                chunk += head(Opcode.MESSAGE, _MESSAGE_FIXED + len(data), channel_id, 0, log_time, log_time)
                chunk += data  # after its head: a head that cannot be packed leaves the chunk whole
                entries = index.get(channel_id)
                if entries is None:
                    entries = index[channel_id] = bytearray()
                entries += entry(log_time, offset)
        finally:  # the chunk's time span covers the messages that went in (all, or those before a bad one)
            if len(chunk) != before:
                self._span(log_time, log_time, first)

    def add_rows(self, log_times: np.ndarray, columns: Sequence[tuple[int, np.ndarray]]) -> None:
        """Many :meth:`add_messages` at once: row ``i`` is ``add_messages(log_times[i], [(c, m[i]) for c, m in columns])``.

        ``columns`` are ``(channel id, (rows, bytes) uint8 matrix)``: each channel's messages of
        one size. The records are built as one numpy record array, byte for byte what the
        rows one by one would write, about 1 µs a row instead of 1 µs a message.
        """
        times = np.asarray(log_times, dtype=np.int64)
        n = times.size
        if n == 0 or not columns:
            return
        if times.min() < 0:
            raise ValueError("log times must be >= 0 ns (MCAP stores them as uint64)")
        layout = np.dtype([field for j, (_, data) in enumerate(columns)
                           for field in ((f"h{j}", _HEAD_DTYPE), (f"d{j}", np.uint8, (data.shape[1],)))])
        rows = np.empty(n, layout)
        for j, (channel_id, data) in enumerate(columns):
            head = rows[f"h{j}"]
            head["opcode"], head["length"], head["channel"] = Opcode.MESSAGE, _MESSAGE_FIXED + data.shape[1], channel_id
            head["sequence"], head["log_time"], head["publish_time"] = 0, times, times
            rows[f"d{j}"] = data
        head_offsets = [layout.fields[f"h{j}"][1] for j in range(len(columns))]  # type: ignore[index]  # a record dtype
        first, base = not self._index, len(self._chunk)
        self._chunk += rows.tobytes()
        starts = base + np.arange(n, dtype=np.int64) * layout.itemsize
        by_channel: dict[int, list[int]] = {}
        for j, (channel_id, _) in enumerate(columns):
            by_channel.setdefault(channel_id, []).append(head_offsets[j])
        for channel_id, offsets in by_channel.items():  # in record order: row by row, column by column
            entries = np.empty((n, len(offsets), 2), dtype="<u8")
            entries[:, :, 0] = times[:, None]
            entries[:, :, 1] = starts[:, None] + np.array(offsets)[None, :]
            self._index.setdefault(channel_id, bytearray()).extend(entries.tobytes())
        self._span(int(times.min()), int(times.max()), first)

    def _span(self, low: int, high: int, first: bool) -> None:
        if first:
            self._chunk_start, self._chunk_end = low, high
        else:
            self._chunk_start, self._chunk_end = min(self._chunk_start, low), max(self._chunk_end, high)

    @property
    def pending(self) -> int:
        """Uncompressed bytes [B] of the chunk in progress."""
        return len(self._chunk)

    def flush(self) -> None:
        """Close the chunk in progress (if it holds a message) and write it with its message indexes."""
        if not self._index:
            return
        records = bytes(self._chunk)
        compressed = self._compress(records)
        chunk = _record(Chunk(compression=self._compression, data=compressed, message_start_time=self._chunk_start,
                              message_end_time=self._chunk_end, uncompressed_crc=zlib.crc32(records),
                              uncompressed_size=len(records)))
        chunk_offset = self._stream.tell()
        index_offsets: dict[int, int] = {}
        parts = [chunk]
        at = chunk_offset + len(chunk)
        for channel_id, entries in self._index.items():
            body = bytes(entries)
            index_offsets[channel_id] = at
            parts += [_INDEX_HEAD.pack(Opcode.MESSAGE_INDEX, 6 + len(body), channel_id, len(body)), body]
            at += _INDEX_HEAD.size + len(body)
        self._stream.write(b"".join(parts))
        # only now, the chunk being in the file: its index entry and counts
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=self._chunk_start, message_end_time=self._chunk_end, chunk_start_offset=chunk_offset,
            chunk_length=len(chunk), message_index_offsets=index_offsets, message_index_length=at - chunk_offset - len(chunk),
            compression=self._compression, compressed_size=len(compressed), uncompressed_size=len(records),
        ))
        for channel_id, entries in self._index.items():
            self._counts[channel_id] = self._counts.get(channel_id, 0) + len(entries) // _INDEX_ENTRY.size
        self._start_time = self._chunk_start if self._start_time is None else min(self._start_time, self._chunk_start)
        self._end_time = max(self._end_time, self._chunk_end)
        self._chunk = bytearray()
        self._index = {}

    def finish(self) -> None:
        """Close the last chunk, then the data end, summary, summary offsets, footer and magic."""
        self.flush()
        self._stream.write(_record(DataEnd(data_section_crc=0)))  # no data CRC, as mcap's default
        summary_start = self._stream.tell()
        builder = RecordBuilder()
        offsets: list[SummaryOffset] = []

        def group(opcode: Opcode, records: Iterable[McapRecord]) -> None:
            begin = builder.count
            for rec in records:
                rec.write(builder)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + begin,
                                         group_length=builder.count - begin))  # also when empty, as mcap

        statistics = Statistics(
            attachment_count=0, channel_count=len(self._channels), channel_message_counts=dict(self._counts),
            chunk_count=len(self._chunk_indexes), message_count=sum(self._counts.values()),
            message_end_time=self._end_time, message_start_time=self._start_time or 0,
            metadata_count=len(self._metadata_indexes), schema_count=len(self._schemas),
        )
        group(Opcode.SCHEMA, self._schemas)
        group(Opcode.CHANNEL, self._channels)
        group(Opcode.STATISTICS, [statistics])
        group(Opcode.CHUNK_INDEX, self._chunk_indexes)
        group(Opcode.ATTACHMENT_INDEX, [])
        group(Opcode.METADATA_INDEX, self._metadata_indexes)
        offset_start = summary_start + builder.count
        for offset in offsets:
            offset.write(builder)
        summary = builder.end()
        crc = zlib.crc32(_FOOTER_CRC_HEAD.pack(Opcode.FOOTER, 8 + 8 + 4, summary_start, offset_start),
                         zlib.crc32(summary))
        footer = _record(Footer(summary_start=summary_start, summary_offset_start=offset_start, summary_crc=crc))
        self._stream.write(summary + footer + MAGIC)
