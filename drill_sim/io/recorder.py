"""Record a run as a rosbag2 directory with MCAP storage, safe against crashes, at full speed.

Crash safety: :class:`BagRecorder` closes the chunk in progress and hands it to the OS about
once per second of *wall* time (``rosbags.rosbag2.Writer`` closes a chunk only every 1 MiB and
has no flush, so a killed run would lose minutes of simulation): a ``kill -9`` then loses at
most that second, and :func:`drill_sim.io.recover.recover` rebuilds a valid bag from what was
flushed.

Speed: samples are kept as they come and written in batches, at each flush (about once a
wall second), after :data:`BATCH_SAMPLES` samples, or before any other message (so the
records are in call order). A batch's CDR is built with numpy for all its samples at once
(:func:`~drill_sim.io.messages.serialize_samples`) and framed as MCAP message records in one
record array (:meth:`~drill_sim.io.mcap_writer.McapWriter.add_rows`, whose files are
byte-identical to ``mcap``'s writer's). Python code interleaved with the simulator's numba
kernels runs several times slower than the same code in a loop of its own (the kernels evict
it from the CPU caches), so the batch costs some 15-70 µs a sample with compression where
encoding each sample as it came cost about 150 µs in a run (rosbags messages and ``mcap``'s
writer: about 600 µs). Message
types, schemas and type hashes still come from rosbags (:mod:`.messages`), so the file is what
``ros2 bag record`` would write: profile ``ros2``, ``ros2msg`` schemas, ``cdr`` messages,
``offered_qos_profiles`` and ``topic_type_hash`` channel metadata, a ``rosbag2`` metadata
record and ``metadata.yaml``.

Log time, publish time and header stamps are all SIMULATED time in nanoseconds.

Faults: :meth:`BagRecorder.preflight` refuses a target that cannot be written (``/proc/x``, a
path under a file, an existing bag) with one :class:`BagError` line before anything runs, and
:meth:`~BagRecorder.open` does the same. A write that fails later (disk full, a file-size
limit) never raises out of a ``write_*`` call: the recorder stops recording, cuts the file
after the last flushed chunk (freeing the half-written one), closes it in place with a footer
(:func:`~drill_sim.io.recover.finish_in_place`, 50 bytes, no index: readers scan it) and
``metadata.yaml`` for what was flushed, sets :attr:`~BagRecorder.failure` (one line naming the
file, the error and how far the bag reaches) and calls ``on_failure`` with it. Later writes are
counted in :attr:`~BagRecorder.dropped` and discarded. The file is written unbuffered through
:class:`_File` so a failed write leaves no stale buffer that a later close could spill.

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
from typing import Any

import numpy as np

from drill_sim.outputs import Outputs

from . import topics as t
from .bagmeta import BagPaths, TopicStats, bag_paths, qos_yaml, serialized_metadata, write_metadata
from .errors import BagError
from .mcap_writer import McapWriter
from .messages import diagnostics_msg, float64_cdr, schema, seconds_to_ns, serialize, serialize_samples, string_msg

#: Uncompressed bytes [B] after which a chunk is closed even before its flush is due (as mcap's default).
CHUNK_SIZE = 1 << 20
#: Samples (and commands) kept before they are encoded and written in one go even if no flush is due yet.
BATCH_SAMPLES = 1024
#: Consecutive samples from which one record array is cheaper than message after message.
ROWS_AT_ONCE = 8


def _library() -> str:
    try:
        return f"drill_sim {version('drill_sim')}; mcap records {version('mcap')}"
    except PackageNotFoundError:
        return "drill_sim"


class _File:
    """The MCAP file, unbuffered: every ``write`` reaches the OS whole or raises OSError."""

    def __init__(self, path: Path) -> None:
        self.fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        while view:
            view = view[os.write(self.fd, view):]
        return len(data)

    def tell(self) -> int:
        # from the OS, not a counter: a signal handler raising between a write and its bookkeeping
        # (SystemExit on SIGTERM) must not leave the offsets in the MCAP index wrong
        return os.lseek(self.fd, 0, os.SEEK_CUR)

    def flush(self) -> None:
        pass  # nothing is buffered

    def fileno(self) -> int:
        return self.fd

    def close(self) -> None:
        if self.fd >= 0:
            fd, self.fd = self.fd, -1
            os.close(fd)


def _reason(err: OSError) -> str:
    return err.strerror or str(err) or type(err).__name__


class BagRecorder:
    """Writes :class:`Outputs` samples, commands and the config to one recording.

    ``path`` as in :func:`drill_sim.io.bagmeta.bag_paths` (``runs/x.mcap`` makes the bag
    directory ``runs/x/``). ``namespace`` prefixes every topic name (root by default).
    ``flush_interval_s`` is wall-clock seconds between flushes (0 flushes after every write);
    ``fsync`` also forces each flush to disk (survives power loss, not only a killed process).
    ``on_failure(message)`` is called once if a write fails (see the module docstring).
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
        on_failure: Callable[[str], None] | None = None,
    ) -> None:
        self.paths: BagPaths = bag_paths(path)
        self.on_failure = on_failure
        self.failure: str | None = None  # why recording stopped (None: recording or closed cleanly)
        self.dropped = 0  # messages not recorded after a failure
        self.namespace = namespace
        self.flush_interval_s = flush_interval_s
        self.fsync = fsync
        self.overwrite = overwrite
        if compression not in ("zstd", "lz4", "", None):
            raise ValueError(f"compression must be 'zstd', 'lz4' or None, got {compression!r}")
        self._compression = compression or ""
        self._clock = clock
        self._lock = threading.Lock()
        self._stream: _File | None = None
        self._writer: McapWriter | None = None
        self._channels: dict[str, int] = {}  # relative topic name -> channel id
        self._stats: dict[str, TopicStats] = {}
        self._start_ns: int | None = None
        self._end_ns = 0
        self._last_flush = 0.0
        self._flushed: tuple[int, dict[str, int], int | None, int] = (0, {}, None, 0)  # offset, counts, start, end
        self._pending: list[Outputs | tuple[int, list[tuple[str, bytes]]]] = []  # samples not yet encoded

    # -- lifecycle -------------------------------------------------------------------------

    def preflight(self, hint: str = "") -> None:
        """Refuse, with one :class:`BagError` line, a target this recorder could not write.

        Creates the bag directory and writes and removes a probe file in it, so an unwritable
        path (``/proc/x``, a path under a file, a read-only file system) or an existing bag
        (without ``overwrite``) fails before a run starts instead of after its set-up.
        ``hint`` is appended to the existing-bag message (e.g. "; pass --overwrite").
        Also loads the message types and their schemas (a quarter of a second, once per
        process), so that :meth:`open` at the start of a run costs about a millisecond.
        """
        directory = self.paths.directory
        try:
            if directory.exists() and not directory.is_dir():
                raise BagError(f"cannot record to {self.paths.mcap}: {directory} exists and is not a directory")
            if directory.is_dir() and any(directory.iterdir()) and not self.overwrite:
                raise BagError(f"{directory} exists and is not empty; not overwriting{hint}")
            directory.mkdir(parents=True, exist_ok=True)
            probe = directory / f".write-test-{os.getpid()}"
            probe.write_bytes(b"drill_sim")
            probe.unlink()
        except OSError as err:
            raise BagError(f"cannot record to {self.paths.mcap}: {_reason(err)}") from None
        for topic in t.ALL_TOPICS:
            schema(topic.msgtype)

    def open(self) -> BagRecorder:
        """Create the bag directory and MCAP file and declare every topic of :mod:`.topics`."""
        if self._writer is not None:
            return self
        directory = self.paths.directory
        try:
            if directory.is_dir() and any(directory.iterdir()):
                if not self.overwrite:
                    raise BagError(f"{directory} exists and is not empty; not overwriting")
                for child in directory.iterdir():
                    if child.is_file():
                        child.unlink()
            directory.mkdir(parents=True, exist_ok=True)
            self._stream = _File(self.paths.mcap)
        except OSError as err:
            raise BagError(f"cannot record to {self.paths.mcap}: {_reason(err)}") from None
        self.failure, self.dropped = None, 0
        writer = McapWriter(self._stream, self._compression)
        try:
            writer.start(profile="ros2", library=_library())  # the first bytes: a full disk shows here
            schema_ids: dict[str, int] = {}
            for topic in t.ALL_TOPICS:
                msgdef, type_hash = schema(topic.msgtype)
                if topic.msgtype not in schema_ids:
                    schema_ids[topic.msgtype] = writer.register_schema(name=topic.msgtype, encoding="ros2msg", data=msgdef)
                name = t.qualify(topic.name, self.namespace)
                qos = qos_yaml(topic.latched, topic.depth)
                self._channels[topic.name] = writer.register_channel(
                    topic=name,
                    message_encoding="cdr",
                    schema_id=schema_ids[topic.msgtype],
                    metadata={"offered_qos_profiles": qos, "topic_type_hash": type_hash},
                )
                self._stats[topic.name] = TopicStats(name, topic.msgtype, type_hash, qos)
        except OSError as err:  # the header is written at once (schemas and channels go with the first chunk)
            self._stream.close()
            self._stream = None
            raise BagError(f"cannot record to {self.paths.mcap}: {_reason(err)}") from None
        self._writer = writer
        self._mark_flushed()
        return self

    def close(self) -> None:
        """Finish the MCAP (summary, indexes) and write ``metadata.yaml``. Idempotent."""
        with self._lock:
            writer = self._writer
            if writer is None:
                return
            assert self._stream is not None
            try:
                try:
                    self._drain_locked()  # the samples kept so far
                finally:  # even if one of them cannot be encoded: the file is finished
                    self._writer = None
                    start = self._start_ns or 0
                    stats = list(self._stats.values())
                    writer.add_metadata("rosbag2", {"serialized_metadata": serialized_metadata(
                        self.paths.mcap.name, stats, start, self._end_ns)})
                    writer.finish()
                    if self.fsync:
                        os.fsync(self._stream.fileno())
                    write_metadata(self.paths, stats, start, self._end_ns)
            except OSError as err:
                self._salvage_locked(err)
            finally:
                if self._stream is not None:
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
            self._write_all_locked([(topic.name, data)], time_ns)

    def write_outputs(self, outputs: Outputs) -> None:
        """One sample on every output topic, all stamped with ``outputs.time``.

        Kept with the samples since the last batch and written with them (see the module
        docstring): at the next flush (about once a wall second), after :data:`BATCH_SAMPLES`
        samples, or before any other message, so the file's record order is the call order.
        """
        with self._lock:
            self._queue_locked(outputs, len(t.OUTPUT_TOPICS))

    def write_serialized(self, time_ns: int, messages: list[tuple[str, bytes]]) -> None:
        """Messages already in CDR (e.g. by ``rclpy.serialization.serialize_message``), by topic name.

        The ROS node serialises what it publishes once, in C, instead of twice: the cheapest
        way to record at the publish rate. Batched like :meth:`write_outputs`.
        """
        named = [(t.topic(name).name, data) for name, data in messages]
        with self._lock:
            self._queue_locked((time_ns, named), len(named))

    def write_command(self, topic: str | t.Topic, time_s: float, value: float) -> None:
        """A command received on one of :data:`~drill_sim.io.topics.INPUT_TOPICS`."""
        name = topic.name if isinstance(topic, t.Topic) else topic
        topic_ = t.topic(name)
        if topic_.direction is not t.Direction.INPUT:
            raise ValueError(f"{name!r} is not a command topic")
        time_ns, data = seconds_to_ns(time_s), float64_cdr(value)  # a ramp sends one per time step
        with self._lock:
            self._queue_locked((time_ns, [(topic_.name, data)]), 1)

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
            try:
                self._flush_locked()
            except OSError as err:
                self._salvage_locked(err)

    # -- internals -------------------------------------------------------------------------

    def _queue_locked(self, item: Outputs | tuple[int, list[tuple[str, bytes]]], messages: int) -> None:
        if self.failure is not None:
            self.dropped += messages
            return
        if self._writer is None:
            raise BagError(f"{self.paths.directory}: recorder is not open")
        self._pending.append(item)
        due = self._clock() - self._last_flush >= self.flush_interval_s
        if due or len(self._pending) >= BATCH_SAMPLES:
            try:
                self._drain_locked()
                if due or self._writer.pending >= CHUNK_SIZE:
                    self._flush_locked()
            except OSError as err:
                self._salvage_locked(err)

    def _write_all_locked(self, messages: list[tuple[str, bytes]], time_ns: int) -> None:
        """Write (after the batch so far), then flush if due; after a failure only count what is dropped."""
        if self.failure is not None:
            self.dropped += len(messages)
            return
        try:
            self._drain_locked()
            self._write_locked(messages, time_ns)
            writer = self._writer
            if writer is not None and (self._clock() - self._last_flush >= self.flush_interval_s
                                       or writer.pending >= CHUNK_SIZE):
                self._flush_locked()
        except OSError as err:
            self._salvage_locked(err)
            self.dropped += len(messages)

    def _write_locked(self, messages: list[tuple[str, bytes]], time_ns: int) -> None:
        if self._writer is None:
            raise BagError(f"{self.paths.directory}: recorder is not open")
        channels, stats = self._channels, self._stats
        self._writer.add_messages(time_ns, [(channels[name], data) for name, data in messages])
        for name, _ in messages:
            stats[name].message_count += 1
        self._start_ns = time_ns if self._start_ns is None else min(self._start_ns, time_ns)
        self._end_ns = max(self._end_ns, time_ns)

    def _drain_locked(self) -> None:
        """Write what was kept, in call order; the samples' CDR built for all of them at once."""
        pending, self._pending = self._pending, []
        samples = [item for item in pending if isinstance(item, Outputs)]
        batches = self._encode(samples)  # one per run of samples with the same station count
        where = [(b, row) for b, (times, _) in enumerate(batches) for row in range(times.size)]
        run: list[tuple[int, int]] = []  # (batch, row) of consecutive samples, to write together
        k = 0
        for item in pending:
            if isinstance(item, Outputs):
                if run and where[k][0] != run[0][0]:
                    self._write_rows_locked(batches[run[0][0]], run[0][1], run[-1][1] + 1)
                    run = []
                run.append(where[k])
                k += 1
                continue
            if run:
                self._write_rows_locked(batches[run[0][0]], run[0][1], run[-1][1] + 1)
                run = []
            self._write_locked(item[1], item[0])
        if run:
            self._write_rows_locked(batches[run[0][0]], run[0][1], run[-1][1] + 1)

    @staticmethod
    def _encode(samples: list[Outputs]) -> list[tuple[np.ndarray, list[tuple[str, np.ndarray]]]]:
        batches = []
        start = 0
        for i in range(1, len(samples) + 1):
            if i == len(samples) or np.size(samples[i].lateral.y) != np.size(samples[start].lateral.y):
                batches.append(serialize_samples(samples[start:i]))
                start = i
        return batches

    def _write_rows_locked(self, batch: tuple[np.ndarray, list[tuple[str, np.ndarray]]], low: int, high: int) -> None:
        """Rows ``low:high`` of an encoded batch: a long run as one record array, a short one message by message."""
        if self._writer is None:
            raise BagError(f"{self.paths.directory}: recorder is not open")
        times, encoded = batch
        columns = [(self._channels[name], rows[low:high]) for name, rows in encoded]
        if high - low >= ROWS_AT_ONCE:
            self._writer.add_rows(times[low:high], columns)
        else:  # a record array costs more to set up than a few messages one by one (commands in between)
            for row in range(high - low):
                self._writer.add_messages(int(times[low + row]), [(cid, rows[row].tobytes()) for cid, rows in columns])
        for name, _ in encoded:
            self._stats[name].message_count += high - low
        first, last = int(times[low:high].min()), int(times[low:high].max())
        self._start_ns = first if self._start_ns is None else min(self._start_ns, first)
        self._end_ns = max(self._end_ns, last)

    def _flush_locked(self) -> None:
        if self._writer is None or self._stream is None:
            return
        self._drain_locked()
        self._writer.flush()
        if self.fsync:
            os.fsync(self._stream.fileno())
        self._last_flush = self._clock()
        self._mark_flushed()

    def _mark_flushed(self) -> None:
        """Remember what is safely in the file: where to cut it, and what metadata.yaml then says."""
        assert self._stream is not None
        counts = {name: stats.message_count for name, stats in self._stats.items()}
        self._flushed = (self._stream.tell(), counts, self._start_ns, self._end_ns)

    def _salvage_locked(self, err: OSError) -> None:
        """A write failed: stop recording, leave a readable bag of what was flushed, report once."""
        from .recover import finish_in_place

        self._writer = None
        self.dropped += sum(len(t.OUTPUT_TOPICS) if isinstance(item, Outputs) else len(item[1]) for item in self._pending)
        self._pending = []
        offset, counts, start, end = self._flushed
        reach = f"t = {end * 1e-9:.3f} s" if start is not None else "its start (no message was flushed)"
        outcome = f"the bag is readable up to {reach}"
        stream, self._stream = self._stream, None
        try:
            if stream is not None:
                finish_in_place(stream.fileno(), offset)
        except OSError:
            outcome = f"the file is cut short; run `drill-sim bag recover {self.paths.directory}` once there is space"
        finally:
            if stream is not None:
                stream.close()
        if outcome.startswith("the bag"):
            stats = [TopicStats(s.name, s.msgtype, s.type_hash, s.offered_qos, counts.get(key, 0))
                     for key, s in self._stats.items()]
            try:
                write_metadata(self.paths, stats, start or 0, end)
            except OSError:
                outcome += f" (no room for metadata.yaml: run `drill-sim bag recover {self.paths.directory}` later)"
        self.failure = f"recording stopped: {self.paths.mcap}: {_reason(err)}; {outcome}"
        if self.on_failure is not None:
            try:
                self.on_failure(self.failure)
            except Exception:  # noqa: BLE001 - a reporting hook must not break the caller's loop
                pass

    @property
    def directory(self) -> Path:
        """The bag directory (what ``ros2 bag play`` and :func:`read_bag` take)."""
        return self.paths.directory
