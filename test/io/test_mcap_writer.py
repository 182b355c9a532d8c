"""The recorder's MCAP writer writes, byte for byte, what ``mcap.writer.Writer`` writes for the same calls."""

from __future__ import annotations

import io

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from drill_sim.io.mcap_writer import McapWriter

_COMPRESSIONS = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "": CompressionType.NONE}

#: one batch: a log time and (channel index, payload) pairs; a flush after the batch or not
_batch = st.tuples(
    st.integers(0, 2**63 - 1),
    st.lists(st.tuples(st.integers(0, 3), st.binary(max_size=64)), max_size=6),
    st.booleans(),
)


def _both(compression: str, batches: list[tuple[int, list[tuple[int, bytes]], bool]],
          metadata: dict[str, str] | None) -> tuple[bytes, bytes]:
    ours, theirs = io.BytesIO(), io.BytesIO()
    mine = McapWriter(ours, compression)
    ref = Writer(theirs, compression=_COMPRESSIONS[compression])
    for w in (mine, ref):
        w.start(profile="ros2", library="test")
        schemas = [w.register_schema(name=f"pkg/msg/T{i}", encoding="ros2msg", data=b"float64 x" * i) for i in range(2)]
        channels = [w.register_channel(topic=f"/t{i}", message_encoding="cdr", schema_id=schemas[i % 2],
                                       metadata={"topic_type_hash": f"RIHS01_{i}", "é": "ü" * i}) for i in range(4)]
    for log_time, messages, flush in batches:
        mine.add_messages(log_time, [(channels[c], data) for c, data in messages])
        for c, data in messages:
            ref.add_message(channel_id=channels[c], log_time=log_time, data=data, publish_time=log_time)
        if flush:
            mine.flush()
            ref.flush()
    if metadata is not None:
        mine.add_metadata("rosbag2", metadata)
        ref.add_metadata("rosbag2", metadata)
    mine.finish()
    ref.finish()
    return ours.getvalue(), theirs.getvalue()


@settings(max_examples=150, deadline=None)
@given(st.sampled_from(sorted(_COMPRESSIONS)), st.lists(_batch, max_size=12),
       st.none() | st.dictionaries(st.text(max_size=8), st.text(max_size=40), max_size=3))
def test_same_bytes_as_the_mcap_writer(compression: str, batches: list, metadata: dict[str, str] | None) -> None:
    ours, theirs = _both(compression, batches, metadata)
    assert ours == theirs


def test_a_file_reads_back_indexed_and_crc_checked() -> None:
    batches = [(k * 1000, [(k % 4, bytes([k]) * 10), ((k + 1) % 4, b"x")], k % 5 == 4) for k in range(40)]
    ours, _ = _both("zstd", batches, {"serialized_metadata": "a: 1"})
    reader = make_reader(io.BytesIO(ours), validate_crcs=True)
    summary = reader.get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == 80 and len(summary.chunk_indexes) == 8
    got = [(channel.topic, message.log_time, message.data) for _, channel, message in reader.iter_messages()]
    want = sorted([(f"/t{c}", t, d) for t, msgs, _ in batches for c, d in msgs], key=lambda m: m[1])
    assert sorted(got, key=lambda m: m[1]) == want
    assert [m.name for m in reader.iter_metadata()] == ["rosbag2"]


def test_a_stamp_that_does_not_fit_leaves_the_chunk_consistent() -> None:
    stream = io.BytesIO()
    w = McapWriter(stream, "zstd")
    w.start(profile="ros2", library="test")
    channel = w.register_channel(topic="/a", message_encoding="cdr", schema_id=0, metadata={})
    w.add_messages(5, [(channel, b"ok")])
    with pytest.raises(Exception):  # noqa: B017 - struct.error: a negative log time has no u64
        w.add_messages(-1, [(channel, b"bad")])
    w.finish()
    reader = make_reader(io.BytesIO(stream.getvalue()), validate_crcs=True)
    assert [m.data for _, _, m in reader.iter_messages()] == [b"ok"]


def test_unknown_compression_is_refused() -> None:
    with pytest.raises(ValueError, match="unknown MCAP chunk compression 'brotli'"):
        McapWriter(io.BytesIO(), "brotli")


@st.composite
def _row_batches(draw: st.DrawFn) -> tuple[list[int], list[tuple[int, np.ndarray]]]:
    n = draw(st.integers(1, 8))
    times = draw(st.lists(st.integers(0, 2**62), min_size=n, max_size=n))
    sizes = draw(st.lists(st.tuples(st.integers(1, 4), st.integers(0, 40)), min_size=1, max_size=5))  # channel, size
    columns = [(channel, np.frombuffer(draw(st.binary(min_size=n * size, max_size=n * size)), np.uint8).reshape(n, size))
               for channel, size in sizes]
    return times, columns


@settings(max_examples=150, deadline=None)
@given(st.lists(_row_batches(), min_size=1, max_size=4), st.sampled_from(sorted(_COMPRESSIONS)))
def test_rows_at_once_are_the_rows_one_by_one(batches: list, compression: str) -> None:
    files = []
    for at_once in (True, False):
        stream = io.BytesIO()
        w = McapWriter(stream, compression)
        w.start(profile="ros2", library="test")
        for i in range(4):
            w.register_channel(topic=f"/t{i}", message_encoding="cdr", schema_id=0, metadata={})
        for times, columns in batches:
            if at_once:
                w.add_rows(np.array(times), columns)
            else:
                for i, time in enumerate(times):
                    w.add_messages(time, [(channel, data[i].tobytes()) for channel, data in columns])
            assert w.pending > 0
        w.finish()
        files.append(stream.getvalue())
    assert files[0] == files[1]


def test_rows_refuse_a_negative_time() -> None:
    w = McapWriter(io.BytesIO(), "")
    with pytest.raises(ValueError, match=">= 0 ns"):
        w.add_rows(np.array([5, -1]), [(1, np.zeros((2, 3), np.uint8))])
    assert w.pending == 0
