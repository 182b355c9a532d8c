"""Repair a recording cut short by a crash or ``kill -9``.

A killed recorder leaves an MCAP file without its summary and footer (and maybe a half-written
chunk at the end), and no ``metadata.yaml``. :class:`~drill_sim.io.recorder.BagRecorder`
flushes whole chunks about once a second, so everything up to the last flush is intact.
:func:`recover` reads the file front to back with ``mcap``'s ``StreamReader`` (which needs no
summary), keeps every complete chunk whose CRC checks, rewrites a valid MCAP in place and
writes ``metadata.yaml``. Usage: ``python -m drill_sim.io.recover runs/x.mcap``.

On a full disk the rewrite (which needs a second copy) fails; :func:`recover` then *finishes
the file where it is*: :func:`finish_in_place` cuts it after the last intact record (which
frees the half-written chunk) and appends a data-end record and a footer without a summary
(50 bytes). Readers (rosbags, ``ros2 bag``, Foxglove) then scan the data section instead of
reading an index: slower to open, same messages. The recorder does the same when a write
fails mid-run (:class:`~drill_sim.io.recorder.BagRecorder`).

A lone ``.mcap`` outside its bag directory (a directory named like the file, or one already
holding ``metadata.yaml``) is repaired without writing ``metadata.yaml`` beside it: the folder
holding it is not a bag and other files there are none of its business.
"""

from __future__ import annotations

import argparse
import os
import struct
import sys
import zlib
from dataclasses import dataclass
from pathlib import Path

from mcap.records import Channel, Footer, Header, Message, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import Writer

from .bagmeta import BagPaths, TopicStats, bag_paths, qos_yaml, serialized_metadata, write_metadata
from .errors import BagError

MAGIC = b"\x89MCAP0\r\n"
_OP_FOOTER, _OP_CHUNK, _OP_DATA_END = 0x02, 0x06, 0x0F
#: What :func:`finish_in_place` appends: a data-end record (CRC 0: not computed), a footer
#: without summary (summary_start 0, summary CRC 0: none) and the closing magic.
TAIL = (struct.pack("<BQI", _OP_DATA_END, 4, 0) + struct.pack("<BQQQI", _OP_FOOTER, 20, 0, 0, 0) + MAGIC)


@dataclass(frozen=True)
class RecoveryResult:
    """What :func:`recover` found and did."""

    directory: Path  # the repaired bag directory
    mcap: Path
    messages: int  # messages kept
    dropped: int  # messages dropped (their channel or schema was lost)
    truncated: bool  # the file had no footer (False: only metadata.yaml was rebuilt)
    metadata: Path | None = None  # the metadata.yaml written (None: a lone .mcap, see the module doc)
    in_place: bool = False  # finished where it is (no room for a rewrite): no summary/index


def _locate(path: Path) -> tuple[BagPaths, bool]:
    """The recording's paths, and whether its folder is its bag directory (metadata.yaml goes there)."""
    if path.is_dir():
        mcaps = sorted(path.glob("*.mcap"))
        if len(mcaps) != 1:
            raise BagError(f"{path}: expected one .mcap file in the bag directory, found {len(mcaps)}")
        return BagPaths(path, mcaps[0]), True
    alt = bag_paths(path)
    if path.is_file():
        in_bag = path.parent.name == path.stem or (path.parent / "metadata.yaml").is_file()
        return BagPaths(path.parent, path), in_bag
    if alt.mcap.is_file():
        return alt, True
    raise BagError(f"{path}: no such recording")


def last_intact_offset(mcap: Path) -> int:
    """Offset just past the last complete record of a cut MCAP (chunks must pass their CRC)."""
    import zstandard

    size = mcap.stat().st_size
    with open(mcap, "rb") as f:
        if f.read(len(MAGIC)) != MAGIC:
            raise BagError(f"{mcap}: not an MCAP recording (no magic)")
        good = f.tell()
        while good + 9 <= size:
            opcode, length = struct.unpack("<BQ", f.read(9))
            end = good + 9 + length
            if end > size or opcode in (_OP_FOOTER, _OP_DATA_END):
                break
            body = f.read(length)
            if opcode == _OP_CHUNK and not _chunk_intact(body, zstandard):
                break
            good = end
    return good


def _chunk_intact(body: bytes, zstandard) -> bool:  # noqa: ANN001 - the module
    try:
        _start, _end, uncompressed_size, crc, name_length = struct.unpack_from("<QQQII", body)
        at = 32
        compression = body[at : at + name_length].decode()
        at += name_length
        (records_length,) = struct.unpack_from("<Q", body, at)
        records = body[at + 8 : at + 8 + records_length]
        if len(records) != records_length:
            return False
        if compression == "zstd":
            records = zstandard.ZstdDecompressor().decompress(records, max_output_size=uncompressed_size)
        elif compression == "lz4":
            import lz4.frame

            records = lz4.frame.decompress(records)
        elif compression:
            return False
        return len(records) == uncompressed_size and (crc == 0 or zlib.crc32(records) == crc)
    except Exception:  # noqa: BLE001 - any decoding failure means the chunk is cut or corrupt
        return False


def finish_in_place(fd: int, offset: int) -> None:
    """Cut the MCAP open as ``fd`` at ``offset`` (a record boundary) and close it with :data:`TAIL`.

    Needs no free space beyond the 50 bytes of the tail once the cut has freed what followed.
    Raises OSError if even that cannot be written.
    """
    os.ftruncate(fd, offset)
    os.lseek(fd, offset, os.SEEK_SET)
    view = memoryview(TAIL)
    while view:
        view = view[os.write(fd, view):]
    os.fsync(fd)


def _scan(mcap: Path) -> tuple[Header | None, dict[int, Schema], dict[int, Channel], list[Message], bool]:
    header: Header | None = None
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    messages: list[Message] = []
    footer = False
    with open(mcap, "rb") as f:
        reader = StreamReader(f, validate_crcs=True, record_size_limit=2**31)
        try:
            for rec in reader.records:
                if isinstance(rec, Header):
                    header = rec
                elif isinstance(rec, Schema):
                    schemas.setdefault(rec.id, rec)
                elif isinstance(rec, Channel):
                    channels.setdefault(rec.id, rec)
                elif isinstance(rec, Message):
                    messages.append(rec)
                elif isinstance(rec, Footer):
                    footer = True
        except Exception:  # noqa: BLE001 - any error past the last good record is the cut
            if header is None:
                raise BagError(f"{mcap}: not an MCAP recording (no valid header)") from None
    return header, schemas, channels, messages, footer


def recover(path: str | os.PathLike[str], *, keep_original: bool = False) -> RecoveryResult:
    """Make the recording at ``path`` (bag directory, its .mcap, or the ``--out`` path) valid.

    A complete file only gets ``metadata.yaml`` (re)written. A truncated one is rewritten in
    place from its intact chunks; ``keep_original`` keeps the cut file as ``*.mcap.truncated``.
    """
    paths, in_bag = _locate(Path(path))
    if paths.mcap.stat().st_size == 0:
        raise BagError(f"{paths.mcap}: empty file, nothing to recover")
    header, schemas, channels, messages, footer = _scan(paths.mcap)
    kept = [m for m in messages if m.channel_id in channels and channels[m.channel_id].schema_id in schemas]
    dropped = len(messages) - len(kept)
    stats, span = _stats(schemas, channels, kept), _span(kept)
    metadata = paths.metadata if in_bag else None
    in_place = False
    if not footer:
        try:
            _rewrite(paths, header, schemas, channels, kept, stats, span, keep_original)
        except OSError:  # no room for the copy (full disk): finish the file where it is
            for leftover in (paths.mcap.with_suffix(".mcap.recovering"), paths.metadata.with_suffix(".yaml.tmp")):
                leftover.unlink(missing_ok=True)
            _finish_file(paths.mcap)
            in_place = True
    if metadata is not None:
        try:
            write_metadata(paths, stats, *span)
        except OSError as err:
            raise BagError(f"{paths.metadata}: cannot write ({err.strerror or err}); the MCAP itself "
                           f"{'was finished in place' if in_place else 'is repaired'}") from None
    return RecoveryResult(paths.directory, paths.mcap, len(kept), dropped, not footer, metadata, in_place)


def _finish_file(mcap: Path) -> None:
    offset = last_intact_offset(mcap)
    fd = os.open(mcap, os.O_RDWR)
    try:
        finish_in_place(fd, offset)
    except OSError as err:
        raise BagError(f"{mcap}: cannot finish the file in place ({err.strerror or err}); free some space") from None
    finally:
        os.close(fd)


def _rewrite(paths: BagPaths, header: Header | None, schemas: dict[int, Schema], channels: dict[int, Channel],
             kept: list[Message], stats: list[TopicStats], span: tuple[int, int], keep_original: bool) -> None:
    """A new, fully indexed MCAP from the intact records (needs room for a second copy)."""
    tmp = paths.mcap.with_suffix(".mcap.recovering")
    try:
        with open(tmp, "wb") as stream:
            writer = Writer(stream)
            writer.start(profile=header.profile if header else "ros2",
                         library=header.library if header else "drill_sim recover")
            schema_map = {
                sid: writer.register_schema(name=s.name, encoding=s.encoding, data=s.data)
                for sid, s in sorted(schemas.items())
            }
            channel_map = {
                cid: writer.register_channel(
                    topic=c.topic,
                    message_encoding=c.message_encoding,
                    schema_id=schema_map.get(c.schema_id, 0),
                    metadata=c.metadata,
                )
                for cid, c in sorted(channels.items())
                if c.schema_id in schema_map
            }
            for m in kept:
                writer.add_message(
                    channel_id=channel_map[m.channel_id], log_time=m.log_time, data=m.data,
                    publish_time=m.publish_time, sequence=m.sequence,
                )
            meta = serialized_metadata(paths.mcap.name, stats, *span)
            writer.add_metadata("rosbag2", {"serialized_metadata": meta})
            writer.finish()
            stream.flush()
            os.fsync(stream.fileno())
        if keep_original:
            os.replace(paths.mcap, paths.mcap.with_suffix(".mcap.truncated"))
        os.replace(tmp, paths.mcap)
    except OSError:
        tmp.unlink(missing_ok=True)
        raise


def _span(messages: list[Message]) -> tuple[int, int]:
    if not messages:
        return 0, 0
    return min(m.log_time for m in messages), max(m.log_time for m in messages)


def _stats(schemas: dict[int, Schema], channels: dict[int, Channel], kept: list[Message]) -> list[TopicStats]:
    counts: dict[int, int] = {}
    for m in kept:
        counts[m.channel_id] = counts.get(m.channel_id, 0) + 1
    return [
        TopicStats(
            name=c.topic,
            msgtype=schemas[c.schema_id].name,
            type_hash=c.metadata.get("topic_type_hash", ""),
            offered_qos=c.metadata.get("offered_qos_profiles", qos_yaml()),
            message_count=counts.get(cid, 0),
        )
        for cid, c in sorted(channels.items())
        if c.schema_id in schemas
    ]


def main(argv: list[str] | None = None) -> int:
    """``python -m drill_sim.io.recover PATH``: repair and print what was kept."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("path", help="bag directory or .mcap file")
    parser.add_argument("--keep-original", action="store_true", help="keep the cut file")
    args = parser.parse_args(argv)
    try:
        res = recover(args.path, keep_original=args.keep_original)
    except BagError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    if res.truncated:
        state = "finished in place (no room for a rewrite)" if res.in_place else "repaired"
    else:
        state = "complete; metadata.yaml rewritten" if res.metadata else "complete"
    where = "" if res.metadata else "; no metadata.yaml written (the file is not in its bag directory)"
    print(f"{res.directory}: {state}, {res.messages} messages kept, {res.dropped} dropped{where}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
