"""Messages: the typestore built from msg_defs encodes a sample faithfully; rosidl reads the same files."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest
from rigs import ROOT, make_outputs

from drill_sim.io import topics
from drill_sim.io.messages import deserialize, drill_state_msg, lateral_state_msg, outputs_to_messages, serialize
from drill_sim.io.resources import msg_dir
from drill_sim.outputs import SCALAR_FIELDS, STATION_FIELDS, BitRegime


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
