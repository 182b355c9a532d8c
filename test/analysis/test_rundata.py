"""A run's signals from any bag: ours (metrics equal the in-memory run's), std_msgs-only, foreign, broken.

Broken and foreign bags give one clear line through the CLI (exit 2).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer

from drill_sim.analysis import rundata, windows
from drill_sim.cli.main import main
from drill_sim.io.messages import typestore
from drill_sim.units import rad_s_to_rpm


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == pytest.approx(b, rel=1e-12, abs=1e-12)


def test_bag_metrics_equal_in_memory_metrics(recorded) -> None:
    bag, result, cfg = recorded
    from_bag = windows.analyze(rundata.from_bag(bag), window=1.0)
    in_memory = windows.analyze(rundata.from_samples(result.samples, cfg), window=1.0)
    lateral = {"peak_radial", "peak_contact_force", "contact_fraction"}  # Samples hold no lateral data
    for key, value in in_memory.whole.items():
        if key not in lateral:
            assert _same(from_bag.whole[key], value), key
    assert len(from_bag.windows) == len(in_memory.windows) == 5
    for wb, wm in zip(from_bag.windows, in_memory.windows):
        assert all(_same(wb[k], wm[k]) for k in wm), (wb, wm)
    assert len(from_bag.stations) == cfg.output.stations
    assert np.isfinite(from_bag.whole["mse"])  # bit radius from the recorded config
    assert from_bag.run.threshold == cfg.output.stick_speed


def write_bag(path: Path, topics: dict[str, tuple[str, list]], dt: float = 0.01) -> Path:
    """topics: name -> (msgtype, values); Float64/Int32 ``data`` fields."""
    store = typestore()
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        for name, (msgtype, values) in topics.items():
            conn = writer.add_connection(name, msgtype, typestore=store)
            for i, v in enumerate(values):
                msg = store.types[msgtype](data=v)
                writer.write(conn, int(round(i * dt * 1e9)), store.serialize_cdr(msg, msgtype))
    return path


def _stick_slip_rpm(n: int = 2000) -> list[float]:
    t = np.arange(n) * 0.01
    phase = np.mod(t, 4.0)
    rad_s = np.where(phase < 1.0, 0.0, 6.0 * (1.0 - np.abs(2.0 * (phase - 1.0) / 3.0 - 1.0)))
    return list(rad_s_to_rpm(rad_s))


def _error(capsys, argv: list[str]) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("drill-sim: error: ") and "\n" not in err and "Traceback" not in err
    return err


def test_std_msgs_only_bag_is_analysed(tmp_path, capsys) -> None:
    rpm = _stick_slip_rpm()
    bag = write_bag(tmp_path / "std", {"/bit/rpm": ("std_msgs/msg/Float64", rpm),
                                       "/top_drive/speed": ("std_msgs/msg/Float64", [2.25] * len(rpm)),
                                       "/bit/wob": ("std_msgs/msg/Float64", [1e5] * len(rpm))})
    assert main(["analyze", str(bag), "--json"]) == 0
    run = json.loads(capsys.readouterr().out)["runs"][0]
    assert run["whole"]["severity"] == pytest.approx(6.0 / 4.5, rel=1e-3)
    assert run["whole"]["stick_cycles"] == 4 and run["whole"]["wob_mean"] == pytest.approx(1e5)
    assert run["whole"]["mse"] is None and any("ROP" in n for n in run["notes"])


def test_foreign_topic_names_via_topic_map(tmp_path, capsys) -> None:
    rpm = _stick_slip_rpm()
    bag = write_bag(tmp_path / "foreign", {"/rig7/bitspeed_rpm": ("std_msgs/msg/Float64", rpm),
                                           "/rig7/imu_count": ("std_msgs/msg/Int32", [1] * 10)})
    err = _error(capsys, ["analyze", str(bag)])
    assert "no bit speed" in err and "--map bit_rpm=" in err
    assert main(["analyze", str(bag), "--map", "bit_rpm=/rig7/bitspeed_rpm", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["runs"][0]["whole"]["stick_cycles"] == 4
    assert "unknown role" in _error(capsys, ["analyze", str(bag), "--map", "speed=/x"])
    assert "not in recording" in _error(capsys, ["analyze", str(bag), "--map", "bit_rpm=/nope"])


def test_unknown_types_only(tmp_path, capsys) -> None:
    bag = write_bag(tmp_path / "ints", {"/counter": ("std_msgs/msg/Int32", [1, 2, 3])})
    assert "no topic of a type this reader knows" in _error(capsys, ["analyze", str(bag)])


def test_missing_empty_and_truncated(recorded, tmp_path, capsys) -> None:
    assert "no such recording" in _error(capsys, ["analyze", str(tmp_path / "nope")])
    (tmp_path / "empty_dir").mkdir()
    assert "not a recording" in _error(capsys, ["analyze", str(tmp_path / "empty_dir")])
    (tmp_path / "zero.mcap").write_bytes(b"")
    assert "empty file" in _error(capsys, ["analyze", str(tmp_path / "zero.mcap")])
    empty = write_bag(tmp_path / "nomsg", {"/bit/rpm": ("std_msgs/msg/Float64", [])})
    assert "no messages" in _error(capsys, ["analyze", str(empty)])
    bag, _, _ = recorded
    cut = tmp_path / "cut.mcap"
    data = next(bag.glob("*.mcap")).read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    err = _error(capsys, ["analyze", str(cut)])
    assert "truncated" in err or "unreadable" in err
    for argv in (["resim", str(cut)], ["bag", "export", str(cut), "--csv", "--out", str(tmp_path / "x")]):
        _error(capsys, argv)


def test_resim_needs_a_config_and_drill_state(tmp_path, capsys) -> None:
    bag = write_bag(tmp_path / "std", {"/bit/rpm": ("std_msgs/msg/Float64", [1.0, 2.0])})
    assert "drill/state" in _error(capsys, ["resim", str(bag)])


def test_too_few_samples(tmp_path, capsys) -> None:
    bag = write_bag(tmp_path / "one", {"/bit/rpm": ("std_msgs/msg/Float64", [10.0])})
    assert "fewer than two" in _error(capsys, ["analyze", str(bag)])
