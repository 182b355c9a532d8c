"""Repair a recording cut short by a crash or ``kill -9``.

A killed recorder leaves an MCAP file without its summary and footer (and maybe a half-written
chunk at the end), and no ``metadata.yaml``. :class:`~drill_sim.io.recorder.BagRecorder`
flushes whole chunks about once a second, so everything up to the last flush is intact.
:func:`recover` reads the file front to back with ``mcap``'s ``StreamReader`` (which needs no
summary), keeps every complete chunk whose CRC checks, rewrites a valid MCAP in place and
writes ``metadata.yaml``. Usage: ``python -m drill_sim.io.recover runs/x.mcap``.
"""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import dataclass
from pathlib import Path

from mcap.records import Channel, Footer, Header, Message, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import Writer

from .bagmeta import BagPaths, TopicStats, bag_paths, qos_yaml, write_metadata
from .errors import BagError


@dataclass(frozen=True)
class RecoveryResult:
    """What :func:`recover` found and did."""

    directory: Path  # the repaired bag directory
    mcap: Path
    messages: int  # messages kept
    dropped: int  # messages dropped (their channel or schema was lost)
    truncated: bool  # the file had no footer (False: only metadata.yaml was rebuilt)


def _locate(path: Path) -> BagPaths:
    if path.is_dir():
        mcaps = sorted(path.glob("*.mcap"))
        if len(mcaps) != 1:
            raise BagError(f"{path}: expected one .mcap file in the bag directory, found {len(mcaps)}")
        return BagPaths(path, mcaps[0])
    if path.is_file():
        return BagPaths(path.parent, path)
    alt = bag_paths(path)
    if alt.mcap.is_file():
        return alt
    raise BagError(f"{path}: no such recording")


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
    paths = _locate(Path(path))
    if paths.mcap.stat().st_size == 0:
        raise BagError(f"{paths.mcap}: empty file, nothing to recover")
    header, schemas, channels, messages, footer = _scan(paths.mcap)
    kept = [m for m in messages if m.channel_id in channels and channels[m.channel_id].schema_id in schemas]
    dropped = len(messages) - len(kept)

    if not footer:
        tmp = paths.mcap.with_suffix(".mcap.recovering")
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
            meta = write_metadata(paths, _stats(schemas, channels, kept), *_span(kept))
            writer.add_metadata("rosbag2", {"serialized_metadata": meta})
            writer.finish()
            stream.flush()
            os.fsync(stream.fileno())
        if keep_original:
            os.replace(paths.mcap, paths.mcap.with_suffix(".mcap.truncated"))
        os.replace(tmp, paths.mcap)
    else:
        write_metadata(paths, _stats(schemas, channels, kept), *_span(kept))
    return RecoveryResult(paths.directory, paths.mcap, len(kept), dropped, not footer)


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
    state = "repaired" if res.truncated else "complete; metadata.yaml rewritten"
    print(f"{res.directory}: {state}, {res.messages} messages kept, {res.dropped} dropped")
    return 0


if __name__ == "__main__":
    sys.exit(main())
