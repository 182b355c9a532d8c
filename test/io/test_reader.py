"""Reading a recording: bad inputs give one-line BagErrors that say what is wrong."""

from __future__ import annotations

from pathlib import Path

import pytest
from rigs import make_outputs
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from drill_sim.io import BagError, BagRecorder, read_bag


def _one_line(exc: pytest.ExceptionInfo[BagError]) -> None:
    assert "\n" not in str(exc.value)


def test_missing_path(tmp_path: Path) -> None:
    with pytest.raises(BagError, match="no such recording") as exc:
        read_bag(tmp_path / "nope.mcap")
    _one_line(exc)


def test_empty_dir_and_empty_file(tmp_path: Path) -> None:
    (tmp_path / "d").mkdir()
    with pytest.raises(BagError, match="not a recording"):
        read_bag(tmp_path / "d")
    (tmp_path / "e.mcap").write_bytes(b"")
    with pytest.raises(BagError, match="empty file"):
        read_bag(tmp_path / "e.mcap")
    (tmp_path / "x.txt").write_text("hi")
    with pytest.raises(BagError, match="not an .mcap file"):
        read_bag(tmp_path / "x.txt")


def test_bag_without_messages(tmp_path: Path) -> None:
    with BagRecorder(tmp_path / "quiet"):
        pass
    with pytest.raises(BagError, match="no messages") as exc:
        read_bag(tmp_path / "quiet")
    _one_line(exc)


def test_truncated_without_recover(tmp_path: Path) -> None:
    with BagRecorder(tmp_path / "full") as rec:
        for i in range(50):
            rec.write_outputs(make_outputs(i))
    data = rec.paths.mcap.read_bytes()
    (tmp_path / "cut").mkdir()
    (tmp_path / "cut" / "cut.mcap").write_bytes(data[: len(data) // 2])
    with pytest.raises(BagError, match=r"truncated.*drill_sim\.io\.recover") as exc:
        read_bag(tmp_path / "cut")
    _one_line(exc)


def test_unknown_type_and_missing_topic(tmp_path: Path) -> None:
    store = get_typestore(Stores.ROS2_HUMBLE)
    path = tmp_path / "foreign"
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/temp", "sensor_msgs/msg/Temperature", typestore=store)
        msg = store.types["sensor_msgs/msg/Temperature"](
            header=store.types["std_msgs/msg/Header"](
                stamp=store.types["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id=""
            ),
            temperature=20.0,
            variance=0.0,
        )
        writer.write(conn, 0, store.serialize_cdr(msg, conn.msgtype))
    with pytest.raises(BagError, match="unknown type sensor_msgs/msg/Temperature"):
        read_bag(path, ["temp"])
    with pytest.raises(BagError, match="topics not in recording: drill/state"):
        read_bag(path, ["drill/state"])
    with pytest.raises(BagError, match="no topic of a type this reader knows"):
        read_bag(path)
