"""Messages: the typestore built from msg_defs encodes a sample faithfully; rosidl reads the same files;
the recorder's fixed-layout CDR is byte-identical to rosbags'."""

from __future__ import annotations

import dataclasses
import math
import struct
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rigs import ROOT, make_outputs

from drill_sim.io import topics
from drill_sim.io.messages import (
    deserialize,
    drill_state_msg,
    float64_cdr,
    float64_msg,
    lateral_state_msg,
    outputs_to_messages,
    seconds_to_ns,
    serialize,
    serialize_outputs,
    serialize_samples,
)
from drill_sim.io.resources import msg_dir
from drill_sim.outputs import SCALAR_FIELDS, STATION_FIELDS, BitRegime, LateralStations, Outputs


def test_a_sample_survives_cdr_encoding_field_by_field() -> None:
    out = make_outputs(7)
    state = deserialize(serialize(drill_state_msg(out), topics.DRILL_STATE), topics.DRILL_STATE)
    assert (state.header.stamp.sec, state.header.stamp.nanosec) == (0, 70_000_000)
    for name in SCALAR_FIELDS:
        assert getattr(state, name) == getattr(out, name), name
    lateral = deserialize(serialize(lateral_state_msg(out), topics.LATERAL_STATE), topics.LATERAL_STATE)
    for name in STATION_FIELDS:
        np.testing.assert_array_equal([getattr(s, name) for s in lateral.stations], getattr(out.lateral, name))
    assert sorted(outputs_to_messages(out)) == sorted(t.name for t in topics.OUTPUT_TOPICS)


def test_rosidl_parses_msg_files() -> None:
    parser = pytest.importorskip("rosidl_adapter.parser")
    specs = {p.stem: parser.parse_message_file("drill_sim_msgs", str(p)) for p in msg_dir().glob("*.msg")}
    assert sorted(specs) == ["DrillState", "LateralState", "LateralStation"]
    assert {c.name: c.value for c in specs["DrillState"].constants} == {f"REGIME_{r.name}": r.value for r in BitRegime}
    assert str(specs["LateralState"].fields[1].type) == "drill_sim_msgs/LateralStation[]"


def test_interface_package_lists_every_msg() -> None:
    cmake = (ROOT / "msg_defs" / "CMakeLists.txt").read_text()
    for p in (ROOT / "msg_defs" / "msg").glob("*.msg"):
        assert f'"msg/{p.name}"' in cmake
    pkg = ET.parse(ROOT / "msg_defs" / "package.xml").getroot()
    assert pkg.get("format") == "3"
    assert pkg.findtext("name") == "drill_sim_msgs"
    assert pkg.findtext("member_of_group") == "rosidl_interface_packages"
    main = ET.parse(ROOT / "package.xml").getroot()
    assert main.findtext("export/build_type") == "ament_python"
    assert "drill_sim_msgs" in [e.text for e in main.findall("exec_depend")]


# -- the recorder's fixed-layout CDR: byte for byte what rosbags' serialize_cdr writes ------------

_ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True, width=64)


@st.composite
def _samples(draw: st.DrawFn) -> Outputs:
    n = draw(st.integers(0, 9))
    column = st.lists(_ANY_FLOAT, min_size=n, max_size=n).map(lambda v: np.array(v, dtype=np.float64))
    values = {name: draw(_ANY_FLOAT) for name in SCALAR_FIELDS if name not in ("regime", "stuck")}
    return Outputs(
        time=draw(st.floats(-2.0e9, 2.0e9)),  # the stamp's seconds are an int32
        regime=draw(st.sampled_from(BitRegime)),
        stuck=draw(st.booleans()),
        lateral=LateralStations(**{name: draw(column) for name in STATION_FIELDS}),
        **values,
    )


@settings(max_examples=300, deadline=None)
@given(_samples())
def test_fixed_layout_cdr_is_byte_identical_to_rosbags(out: Outputs) -> None:
    expected = [(name, serialize(msg, topics.topic(name).msgtype)) for name, msg in outputs_to_messages(out).items()]
    assert serialize_outputs(out) == expected


def test_fixed_layout_cdr_of_a_simulated_sample() -> None:
    out = make_outputs(3, n_stations=5)
    encoded = dict(serialize_outputs(out))
    assert [name for name, _ in serialize_outputs(out)] == [t.name for t in topics.OUTPUT_TOPICS]
    assert len(encoded["bit/rpm"]) == 12 and len(encoded["drill/state"]) == 118 and len(encoded["lateral/state"]) == 228
    back = deserialize(encoded["lateral/state"], topics.LATERAL_STATE)
    np.testing.assert_array_equal([s.contact_force for s in back.stations], out.lateral.contact_force)


def test_fixed_layout_cdr_refuses_what_rosbags_refuses() -> None:
    out = make_outputs(1, n_stations=4)
    ragged = dataclasses.replace(out, lateral=dataclasses.replace(out.lateral, y=np.zeros(3)))
    with pytest.raises(ValueError):
        lateral_state_msg(ragged)
    with pytest.raises(ValueError, match="one value per station"):
        serialize_outputs(ragged)
    with pytest.raises(ValueError, match="one value per station"):  # a batch whose station count changes
        serialize_samples([out, make_outputs(2, n_stations=5)])
    late = dataclasses.replace(out, time=-3.0e9)  # a stamp beyond int32 seconds
    with pytest.raises(struct.error):
        serialize(drill_state_msg(late), topics.DRILL_STATE)
    with pytest.raises(ValueError, match="does not fit the int32 seconds"):
        serialize_outputs(late)
    with pytest.raises(ValueError, match="not a finite number of seconds"):
        serialize_outputs(dataclasses.replace(out, time=math.inf))
    with pytest.raises(ValueError, match="uint8"):
        serialize_outputs(dataclasses.replace(out, regime=300))


@settings(max_examples=60, deadline=None)
@given(st.lists(_samples(), min_size=1, max_size=6).map(
    lambda batch: [dataclasses.replace(s, lateral=batch[0].lateral) for s in batch]))  # one station count
def test_a_batch_is_its_samples_one_by_one(batch: list[Outputs]) -> None:
    times, encoded = serialize_samples(batch)
    assert times.tolist() == [seconds_to_ns(s.time) for s in batch]
    for i, sample in enumerate(batch):
        assert [(name, rows[i].tobytes()) for name, rows in encoded] == serialize_outputs(sample)


@settings(max_examples=200, deadline=None)
@given(st.floats(allow_nan=True, allow_infinity=True) | st.integers(-(2**53), 2**53))
def test_float64_cdr_is_byte_identical_to_rosbags(value: float) -> None:
    assert float64_cdr(value) == serialize(float64_msg(value), topics.FLOAT64)


@settings(max_examples=200, deadline=None)
@given(st.floats(-2.0e9, 2.0e9))
def test_clock_cdr_is_byte_identical_to_rosbags(time_s: float) -> None:
    from drill_sim.io.messages import clock_cdr, typestore

    store = typestore()
    Clock, Time = store.types["rosgraph_msgs/msg/Clock"], store.types["builtin_interfaces/msg/Time"]
    sec, nanosec = divmod(seconds_to_ns(time_s), 1_000_000_000)
    expected = serialize(Clock(clock=Time(sec=sec, nanosec=nanosec)), "rosgraph_msgs/msg/Clock")
    assert clock_cdr(time_s) == expected


def test_clock_cdr_refuses_a_time_beyond_the_stamp() -> None:
    from drill_sim.io.messages import clock_cdr

    for bad in (math.nan, math.inf, 3.0e9):
        with pytest.raises(ValueError):
            clock_cdr(bad)
