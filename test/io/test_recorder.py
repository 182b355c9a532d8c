"""A recording reads back exactly what was written, opens in the standard tools, and survives SIGTERM."""

from __future__ import annotations

import io
import signal
from pathlib import Path

import numpy as np
import pytest
import yaml
from io_samples import FLUSHED, check_prefix, run_until_ready
from rigs import make_outputs
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from drill_sim.io import BagError, BagRecorder, read_bag, read_config, topics
from drill_sim.outputs import SCALAR_FIELDS, STATION_FIELDS

N = 120
CONFIG = "rig:\n  length: 1000.0\n"


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("runs") / "default.mcap"
    with BagRecorder(out) as rec:
        rec.write_config(CONFIG)
        for i in range(N):
            rec.write_outputs(make_outputs(i))
            if i % 10 == 0:
                rec.write_command(topics.TOP_DRIVE_SPEED_CMD, i * 0.01, 1.0 + i)
        rec.write_command("hook_load_cmd", 0.5, 9.0e4)
    return out


def test_layout_is_a_rosbag2_directory(bag: Path) -> None:
    directory = bag.with_suffix("")
    assert sorted(p.name for p in directory.iterdir()) == ["default.mcap", "metadata.yaml"]
    info = yaml.safe_load((directory / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["storage_identifier"] == "mcap"
    assert info["relative_file_paths"] == ["default.mcap"]
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]}
    assert counts["/drill/state"] == N
    assert counts["/drill_sim/config"] == 1
    assert counts["/top_drive/speed_cmd"] == N // 10
    assert info["duration"]["nanoseconds"] == round((N - 1) * 0.01 * 1e9)


def test_round_trip_drill_state(bag: Path) -> None:
    data = read_bag(bag)
    samples = [make_outputs(i) for i in range(N)]
    state = data["drill/state"]
    assert state.topic == "/drill/state"
    np.testing.assert_allclose(state.time, [s.time for s in samples], rtol=0, atol=1e-12)
    for field in SCALAR_FIELDS:
        np.testing.assert_array_equal(state[field], [getattr(s, field) for s in samples], field)
    np.testing.assert_array_equal(state["stamp_ns"], state.time_ns)  # stamp = simulated time


def test_round_trip_scalars_lateral_wrench(bag: Path) -> None:
    data = read_bag(bag)
    samples = [make_outputs(i) for i in range(N)]
    pairs = {"bit/rpm": "bit_rpm", "bit/wob": "wob", "bit/tob": "tob",
             "top_drive/speed": "top_drive_speed", "top_drive/torque": "motor_torque",
             "hook_load": "hook_load"}
    for name, field in pairs.items():
        np.testing.assert_array_equal(data[name].value, [getattr(s, field) for s in samples])
        assert len(data[name].time) == N
    lat = data["lateral/state"]
    assert lat["y"].shape == (N, 5)
    for field in STATION_FIELDS:
        np.testing.assert_array_equal(lat[field], np.stack([getattr(s.lateral, field) for s in samples]))
    wrench = data["bit/wrench"]
    np.testing.assert_array_equal(wrench["force_z"], [s.wob for s in samples])
    np.testing.assert_array_equal(wrench["torque_z"], [s.tob for s in samples])
    assert not wrench["force_x"].any()
    cmd = data["top_drive/speed_cmd"]
    np.testing.assert_allclose(cmd.time, np.arange(0, N, 10) * 0.01)
    np.testing.assert_array_equal(cmd.value, 1.0 + np.arange(0, N, 10))
    assert read_config(bag) == CONFIG
    assert len(data["top_drive/torque_cmd"]) == 0


def test_reads_dir_file_and_out_path_alike(bag: Path) -> None:
    directory = bag.with_suffix("")
    for path in (bag, directory, directory / "default.mcap"):
        assert len(read_bag(path, ["drill/state"])["drill/state"]) == N


def test_anyreader_opens_and_decodes(bag: Path) -> None:
    with AnyReader([bag.with_suffix("")]) as reader:
        names = {c.topic: c.msgtype for c in reader.connections}
        assert names["/drill/state"] == topics.DRILL_STATE
        assert names["/bit/wrench"] == topics.WRENCH_STAMPED
        conns = [c for c in reader.connections if c.topic == "/lateral/state"]
        conn, ts, raw = next(reader.messages(connections=conns))
        msg = reader.deserialize(raw, conn.msgtype)
        assert ts == 0 and len(msg.stations) == 5


def test_mcap_reader_has_embedded_schemas(bag: Path) -> None:
    with open(bag.with_suffix("") / "default.mcap", "rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        summary = reader.get_summary()
        assert header.profile == "ros2"
        assert summary is not None
        schemas = {s.name: s for s in summary.schemas.values()}
        for name in (topics.DRILL_STATE, topics.LATERAL_STATE, topics.FLOAT64, topics.WRENCH_STAMPED):
            assert schemas[name].encoding == "ros2msg"
        assert b"float64 depth_of_cut" in schemas[topics.DRILL_STATE].data
        assert b"MSG: drill_sim_msgs/LateralStation" in schemas[topics.LATERAL_STATE].data
        channel = next(c for c in summary.channels.values() if c.topic == "/drill/state")
        assert channel.message_encoding == "cdr"
        assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
        assert "offered_qos_profiles" in channel.metadata
        assert summary.statistics.channel_message_counts[channel.id] == N
        assert "rosbag2" in {m.name for m in reader.iter_metadata()}


def test_namespace_prefixes_every_topic(tmp_path: Path) -> None:
    with BagRecorder(tmp_path / "ns", namespace="rig1") as rec:
        rec.write_outputs(make_outputs(0))
    data = read_bag(tmp_path / "ns")
    assert data["rig1/drill/state"].topic == "/rig1/drill/state"
    assert "drill/state" not in data


def test_flush_interval_flushes_by_wall_clock(tmp_path: Path) -> None:
    now = [0.0]
    rec = BagRecorder(tmp_path / "clock", flush_interval_s=1.0, clock=lambda: now[0]).open()
    mcap = rec.paths.mcap
    try:
        rec.write_outputs(make_outputs(0))
        size_before = mcap.stat().st_size
        now[0] = 1.5
        rec.write_outputs(make_outputs(1))
        assert mcap.stat().st_size > size_before + 500  # a whole chunk went out
    finally:
        rec.close()


def test_recorder_misuse(tmp_path: Path) -> None:
    with BagRecorder(tmp_path / "a") as rec:
        rec.write_outputs(make_outputs(0))
        with pytest.raises(ValueError, match="not a command topic"):
            rec.write_command("bit/wob", 0.0, 1.0)
        with pytest.raises(KeyError, match="unknown drill_sim topic"):
            rec.write_command("no/such", 0.0, 1.0)
    with pytest.raises(BagError, match="not open"):
        rec.write_outputs(make_outputs(1))
    rec.close()  # idempotent
    with pytest.raises(BagError, match="exists and is not empty"):
        BagRecorder(tmp_path / "a").open()
    with BagRecorder(tmp_path / "a", overwrite=True) as rec2:
        rec2.write_outputs(make_outputs(5))
    assert len(read_bag(tmp_path / "a")["drill/state"]) == 1


def test_sigterm_closes_the_bag(tmp_path: Path) -> None:
    out = tmp_path / "term.mcap"
    proc = run_until_ready(out, "term")
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=20) == 128 + signal.SIGTERM
    directory = out.with_suffix("")
    assert (directory / "metadata.yaml").is_file()  # closed cleanly: no recover needed
    n = check_prefix(out, FLUSHED + 1)
    assert read_config(out) == "mode: term\n"
    assert n > FLUSHED


def test_samples_written_in_batches_keep_the_call_order_with_other_messages(tmp_path: Path,
                                                                            monkeypatch: pytest.MonkeyPatch) -> None:
    from mcap.records import Channel, Message
    from mcap.stream_reader import StreamReader

    from drill_sim.io import recorder as recorder_module
    from drill_sim.io.messages import serialize_outputs

    monkeypatch.setattr(recorder_module, "BATCH_SAMPLES", 30)  # batches end mid-run, not only at flushes

    def record(path: Path, batched: bool) -> bytes:
        with BagRecorder(path, flush_interval_s=1e9, clock=lambda: 0.0) as rec:
            rec.write_config(CONFIG)
            for i in range(70):
                sample = make_outputs(i)
                if batched:
                    rec.write_outputs(sample)
                else:  # one message at a time, as the node writes what it published
                    rec.write_serialized(round(sample.time * 1e9), serialize_outputs(sample))
                if i % 9 == 4 or 50 <= i < 60:  # long runs of samples (one record array), then a ramp
                    rec.write_command(topics.HOOK_LOAD_CMD, sample.time, 1e5 + i)
                if i == 25:
                    rec.flush()
        return rec.paths.mcap.read_bytes()

    batched, one_by_one = record(tmp_path / "a" / "run", True), record(tmp_path / "b" / "run", False)
    assert batched == one_by_one  # the same file, byte for byte
    records = list(StreamReader(io.BytesIO(batched)).records)
    topic = {r.id: r.topic for r in records if isinstance(r, Channel)}
    order = [(topic[r.channel_id], r.log_time) for r in records if isinstance(r, Message)]
    commands = [i for i, (name, _) in enumerate(order) if name == "/hook_load_cmd"]
    assert len(commands) == 17  # at samples 4, 13, 22, 31, 40, 49, 50..59, 67
    for i in commands:  # each command between the sample it followed and the next one
        assert order[i - 1][0] == "/lateral/state" and order[i + 1][0] == "/drill/state"
        assert order[i - 1][1] == order[i][1] < order[i + 1][1]
