"""Record a run as a rosbag2 directory with MCAP storage, safe against crashes.

Why the ``mcap`` library's writer and not ``rosbags.rosbag2.Writer``: rosbags closes a chunk
only every 1 MiB and has no flush, so a killed run would lose everything since the last MiB
(at a few kB per sample, minutes of simulation). ``mcap.writer.Writer.flush()`` closes the
chunk in progress and pushes it to the OS, so :class:`BagRecorder` calls it about once per
second of *wall* time: a ``kill -9`` then loses at most that second, and
:func:`drill_sim.io.recover.recover` rebuilds a valid bag from what was flushed. Message
types, schemas and CDR encoding still come from rosbags (:mod:`.messages`), so the file is
exactly what ``ros2 bag record`` would write: profile ``ros2``, ``ros2msg`` schemas, ``cdr``
messages, ``offered_qos_profiles`` and ``topic_type_hash`` channel metadata, a ``rosbag2``
metadata record and ``metadata.yaml``.

Log time, publish time and header stamps are all SIMULATED time in nanoseconds.

Stopping: the recorder installs no signal handler. Use it as a context manager (or call
:meth:`BagRecorder.close` in ``finally``); a SIGINT/SIGTERM handler that raises
``KeyboardInterrupt``/``SystemExit`` (or sets a flag the loop checks, which is safer since it
never interrupts a write half-way) then closes the bag with its summary and ``metadata.yaml``.
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from types import TracebackType
from typing import IO, Any

from mcap.writer import CompressionType, Writer

from drill_sim.outputs import Outputs

from . import topics as t
from .bagmeta import BagPaths, TopicStats, bag_paths, qos_yaml, write_metadata
from .errors import BagError
from .messages import diagnostics_msg, encode_outputs, float64_msg, schema_text, seconds_to_ns, serialize, string_msg
from .messages import typestore


def _library() -> str:
    try:
        return f"drill_sim {version('drill_sim')}; mcap {version('mcap')}"
    except PackageNotFoundError:
        return "drill_sim"


class BagRecorder:
    """Writes :class:`Outputs` samples, commands and the config to one recording.

    ``path`` as in :func:`drill_sim.io.bagmeta.bag_paths` (``runs/x.mcap`` makes the bag
    directory ``runs/x/``). ``namespace`` prefixes every topic name (root by default).
    ``flush_interval_s`` is wall-clock seconds between flushes (0 flushes after every write);
    ``fsync`` also forces each flush to disk (survives power loss, not only a killed process).
    Thread-safe: the ROS node may record commands from callback threads.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        namespace: str = "/",
        flush_interval_s: float = 1.0,
        compression: str | None = "zstd",
        fsync: bool = False,
        overwrite: bool = False,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.paths: BagPaths = bag_paths(path)
        self.namespace = namespace
        self.flush_interval_s = flush_interval_s
        self.fsync = fsync
        self.overwrite = overwrite
        self._compression = {
            "zstd": CompressionType.ZSTD,
            "lz4": CompressionType.LZ4,
            None: CompressionType.NONE,
            "": CompressionType.NONE,
        }[compression]
        self._clock = clock
        self._lock = threading.Lock()
        self._stream: IO[bytes] | None = None
        self._writer: Writer | None = None
        self._channels: dict[str, int] = {}  # relative topic name -> channel id
        self._stats: dict[str, TopicStats] = {}
        self._start_ns: int | None = None
        self._end_ns = 0
        self._last_flush = 0.0

    # -- lifecycle -------------------------------------------------------------------------

    @property
    def is_open(self) -> bool:
        return self._writer is not None

    def open(self) -> BagRecorder:
        """Create the bag directory and MCAP file and declare every topic of :mod:`.topics`."""
        if self._writer is not None:
            return self
        directory = self.paths.directory
        if directory.exists() and any(directory.iterdir()):
            if not self.overwrite:
                raise BagError(f"{directory} exists and is not empty; not overwriting")
            for child in directory.iterdir():
                if child.is_file():
                    child.unlink()
        directory.mkdir(parents=True, exist_ok=True)
        self._stream = open(self.paths.mcap, "wb")  # noqa: SIM115 - closed in close()
        writer = Writer(self._stream, compression=self._compression)
        writer.start(profile="ros2", library=_library())
        store = typestore()
        schema_ids: dict[str, int] = {}
        for topic in t.ALL_TOPICS:
            if topic.msgtype not in schema_ids:
                schema_ids[topic.msgtype] = writer.register_schema(
                    name=topic.msgtype, encoding="ros2msg", data=schema_text(topic.msgtype).encode()
                )
            name = t.qualify(topic.name, self.namespace)
            type_hash = store.hash_rihs01(topic.msgtype)
            qos = qos_yaml(topic.latched)
            self._channels[topic.name] = writer.register_channel(
                topic=name,
                message_encoding="cdr",
                schema_id=schema_ids[topic.msgtype],
                metadata={"offered_qos_profiles": qos, "topic_type_hash": type_hash},
            )
            self._stats[topic.name] = TopicStats(name, topic.msgtype, type_hash, qos)
        self._writer = writer
        self._last_flush = self._clock()
        return self

    def close(self) -> None:
        """Finish the MCAP (summary, indexes) and write ``metadata.yaml``. Idempotent."""
        with self._lock:
            writer, self._writer = self._writer, None
            if writer is None:
                return
            assert self._stream is not None
            try:
                start = self._start_ns or 0
                meta = write_metadata(self.paths, list(self._stats.values()), start, self._end_ns)
                writer.add_metadata("rosbag2", {"serialized_metadata": meta})
                writer.finish()
                self._stream.flush()
                if self.fsync:
                    os.fsync(self._stream.fileno())
            finally:
                self._stream.close()
                self._stream = None

    def __enter__(self) -> BagRecorder:
        return self.open()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    # -- writing ---------------------------------------------------------------------------

    def write_message(self, topic_name: str, time_ns: int, msg: Any) -> None:
        """Serialise ``msg`` and write it on ``topic_name`` (relative) at simulated ``time_ns``."""
        topic = t.topic(topic_name)
        data = serialize(msg, topic.msgtype)
        with self._lock:
            self._write_locked(topic.name, time_ns, data)
            self._maybe_flush_locked()

    def write_outputs(self, outputs: Outputs) -> None:
        """One sample on every output topic, all stamped with ``outputs.time``."""
        time_ns = seconds_to_ns(outputs.time)
        encoded = encode_outputs(outputs)
        with self._lock:
            for name, data in encoded:
                self._write_locked(name, time_ns, data)
            self._maybe_flush_locked()

    def write_serialized(self, time_ns: int, messages: list[tuple[str, bytes]]) -> None:
        """Messages already in CDR (e.g. by ``rclpy.serialization.serialize_message``), by topic name.

        The ROS node serialises what it publishes once, in C, instead of twice: the cheapest
        way to record at the publish rate.
        """
        with self._lock:
            for name, data in messages:
                self._write_locked(t.topic(name).name, time_ns, data)
            self._maybe_flush_locked()

    def write_command(self, topic: str | t.Topic, time_s: float, value: float) -> None:
        """A command received on one of :data:`~drill_sim.io.topics.INPUT_TOPICS`."""
        name = topic.name if isinstance(topic, t.Topic) else topic
        if t.topic(name).direction is not t.Direction.INPUT:
            raise ValueError(f"{name!r} is not a command topic")
        self.write_message(name, seconds_to_ns(time_s), float64_msg(value))

    def write_config(self, yaml_text: str, time_s: float = 0.0) -> None:
        """The resolved configuration, once; flushed at once so even a crash keeps it."""
        self.write_message(t.CONFIG.name, seconds_to_ns(time_s), string_msg(yaml_text))
        self.flush()

    def write_diagnostics(self, time_s: float, name: str, level: int, message: str, values: dict[str, str]) -> None:
        """The node's health (timing, solver, refused inputs, watchdog) at simulated time ``time_s``."""
        self.write_message(t.DIAGNOSTICS.name, seconds_to_ns(time_s),
                           diagnostics_msg(seconds_to_ns(time_s), name, level, message, values))

    def flush(self) -> None:
        """Close the chunk in progress and hand it to the OS (and the disk if ``fsync``)."""
        with self._lock:
            self._flush_locked()

    # -- internals -------------------------------------------------------------------------

    def _write_locked(self, name: str, time_ns: int, data: bytes) -> None:
        if self._writer is None:
            raise BagError(f"{self.paths.directory}: recorder is not open")
        self._writer.add_message(
            channel_id=self._channels[name], log_time=time_ns, data=data, publish_time=time_ns
        )
        self._stats[name].message_count += 1
        self._start_ns = time_ns if self._start_ns is None else min(self._start_ns, time_ns)
        self._end_ns = max(self._end_ns, time_ns)

    def _maybe_flush_locked(self) -> None:
        if self._clock() - self._last_flush >= self.flush_interval_s:
            self._flush_locked()

    def _flush_locked(self) -> None:
        if self._writer is None or self._stream is None:
            return
        self._writer.flush()
        if self.fsync:
            os.fsync(self._stream.fileno())
        self._last_flush = self._clock()

    @property
    def directory(self) -> Path:
        """The bag directory (what ``ros2 bag play`` and :func:`read_bag` take)."""
        return self.paths.directory
