"""``drill-sim bag export --las``: a LAS 2.0 log that lasio reads back with the recorded values.

The round trip writes the recorded run as LAS, reads it with ``lasio`` (the reader drilling
tools use in Python) and compares every channel with the bag's ``drill/state`` converted to the
LAS units, within half the last written digit. Hostile inputs (a broken bag, a bag without
``drill/state``, an unwritable output) give one line and exit 2.
"""

from __future__ import annotations

import math
from pathlib import Path

import lasio
import numpy as np
import pytest
import yaml
from test_rundata import _error, write_bag

from drill_sim import config
from drill_sim.cli.main import main
from drill_sim.io.reader import read_bag
from drill_sim.io.recorder import BagRecorder
from drill_sim.outputs import BitRegime, LateralStations, Outputs
from drill_sim.playback import las as las_export

README = Path(__file__).resolve().parents[2] / "README.md"


def _half_digit(fmt: str) -> float:
    """Rounding error of a ``%.Nf`` / ``%d`` column."""
    return 0.5 if fmt == "%d" else 0.5 * 10.0 ** -int(fmt[2:-1])


def test_round_trip_through_lasio_gives_the_recorded_values(recorded, tmp_path, capsys) -> None:
    bag, _, cfg = recorded
    out = tmp_path / "run.las"
    assert main(["bag", "export", str(bag), "--las", "--out", str(out)]) == 0
    assert capsys.readouterr().out.strip() == f"wrote {out}"
    log = lasio.read(out)
    state = read_bag(bag)["drill/state"]

    assert [c.mnemonic for c in log.curves] == [c.mnemonic for c in las_export.CURVES]
    assert {c.mnemonic: c.unit for c in log.curves} == {c.mnemonic: c.unit for c in las_export.CURVES}
    expected = {
        "TIME": state.time, "RPM": state["top_drive_speed"] * 60 / (2 * math.pi), "BRPM": state["bit_rpm"],
        "WOB": state["wob"] / 1e3, "TQA": state["surface_torque"] / 1e3, "TOB": state["tob"] / 1e3,
        "HKLD": state["hook_load"] / 1e3, "ROP": state["rop"] * 3600.0, "DBTM": state["bit_depth"],
        "STICK": state["stuck"].astype(float),
    }
    for curve in las_export.CURVES:
        np.testing.assert_allclose(log[curve.mnemonic], expected[curve.mnemonic], rtol=0,
                                   atol=_half_digit(curve.fmt) * 1.0001, err_msg=curve.mnemonic)
    assert 0 < log["STICK"].sum() < len(state)  # the run sticks and slips: the flag is not constant
    assert log.well["STRT"].value == pytest.approx(state.time[0])
    assert log.well["STOP"].value == pytest.approx(state.time[-1])
    assert log.well["STEP"].value == pytest.approx(1.0 / cfg.output.rate)
    assert log.well["NULL"].value == las_export.NULL
    assert log.well["WELL"].value == bag.name
    assert log.version["VERS"].value == 2.0

    # the run's configuration: ~Other rebuilds it exactly, ~Parameter holds every key
    assert config.from_mapping(yaml.safe_load(log.other)) == cfg
    flat = config.flat(cfg)
    params = {item.mnemonic: item for item in log.params}
    for key, value in flat.items():
        item = params[key.upper().replace(".", "_")]
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            assert float(item.value) == pytest.approx(value, rel=1e-12), key
    assert params["TOP_DRIVE_SPEED_KP"].unit == "N.m.s/rad"
    assert params["BIT_RGD_INTRINSIC_SPECIFIC_ENERGY"].unit == "Pa"
    out.read_text(encoding="ascii")  # LAS 2.0 is ASCII


def test_default_output_is_beside_the_bag(recorded, tmp_path, capsys) -> None:
    bag, _, _ = recorded
    copy = tmp_path / "copied"
    copy.mkdir()
    for f in bag.iterdir():
        (copy / f.name).write_bytes(f.read_bytes())
    assert main(["bag", "export", str(copy), "--las"]) == 0
    assert (tmp_path / "copied.las").is_file()
    assert lasio.read(tmp_path / "copied.las")["TIME"].size > 2


def _sample(time: float, wob: float, stuck: bool) -> Outputs:
    lateral = LateralStations(*(np.zeros(1) for _ in range(5)))
    return Outputs(time=time, bit_speed=0.0 if stuck else 3.0, bit_rpm=0.0 if stuck else 28.6, wob=wob, tob=2e3,
                   surface_torque=5e3, top_drive_speed=3.0, top_drive_speed_cmd=3.0, motor_torque=5e3,
                   hook_load=9.5e5, depth_of_cut=1e-3, rop=5e-3, bit_depth=5000.0 + time, regime=BitRegime.CUTTING,
                   stuck=stuck, lateral=lateral)


def test_namespaced_irregular_bag_with_missing_values(tmp_path, capsys) -> None:
    """A rig in a namespace, samples at uneven times, a NaN channel: found, STEP 0, NULL."""
    rec = BagRecorder(tmp_path / "ns.mcap", namespace="/rig1").open()
    times = [0.0, 0.01, 0.03, 0.03, 0.06]  # a repeated stamp (dropped) and uneven steps
    for i, time in enumerate(times):
        rec.write_outputs(_sample(time, math.nan if i == 1 else 1e5, stuck=i == 2))
    rec.close()
    out = tmp_path / "logs"
    assert main(["bag", "export", str(rec.directory), "--las", "--out", str(out)]) == 0
    log = lasio.read(out / "ns.las")
    np.testing.assert_allclose(log["TIME"], [0.0, 0.01, 0.03, 0.06])
    assert log.well["STEP"].value == 0.0
    assert math.isnan(log["WOB"][1]) and log["WOB"][0] == pytest.approx(100.0)
    assert "-999.25" in (out / "ns.las").read_text()  # NaN is written as the NULL value
    np.testing.assert_array_equal(log["STICK"], [0, 0, 1, 0])
    assert log.other == ""  # no config recorded: nothing invented


def test_readme_lists_the_mnemonic_table() -> None:
    assert las_export.markdown_table() in README.read_text(), "update the README's LAS table"


def test_hostile_inputs_give_one_line(recorded, tmp_path, capsys) -> None:
    bag, _, _ = recorded
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    err = _error(capsys, ["bag", "export", str(bag), "--las", "--out", str(blocker / "sub" / "x.las")])
    assert "cannot write" in err and "x.las" in err
    err = _error(capsys, ["bag", "export", str(bag), "--csv", "--out", str(blocker / "csv")])
    assert "cannot write" in err

    cut = tmp_path / "cut.mcap"
    data = next(bag.glob("*.mcap")).read_bytes()
    cut.write_bytes(data[: len(data) // 3])
    err = _error(capsys, ["bag", "export", str(cut), "--las", "--out", str(tmp_path / "cut.las")])
    assert "truncated" in err or "unreadable" in err
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"\x89MCAP0\r\n" + bytes(range(256)) * 4)
    _error(capsys, ["bag", "export", str(garbage), "--las"])

    std = write_bag(tmp_path / "std", {"/bit/rpm": ("std_msgs/msg/Float64", [1.0, 2.0, 3.0])})
    err = _error(capsys, ["bag", "export", str(std), "--las"])
    assert "drill/state" in err
    err = _error(capsys, ["bag", "export", str(bag), "--las", "--topics", "bit/rpm"])
    assert "--topics" in err
    assert not (tmp_path / "cut.las").exists()
