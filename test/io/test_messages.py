"""The .msg files parse with ROS's own rosidl parser (what colcon will run on msg_defs)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from drill_sim.io.resources import msg_dir

ROOT = Path(__file__).resolve().parents[2]


def test_rosidl_parses_msg_files() -> None:
    parser = pytest.importorskip("rosidl_adapter.parser")
    specs = {p.stem: parser.parse_message_file("drill_sim_msgs", str(p)) for p in msg_dir().glob("*.msg")}
    state = specs["DrillState"]
    assert [c.name for c in state.constants] == [
        "REGIME_OFF_BOTTOM", "REGIME_CUTTING", "REGIME_STICK", "REGIME_SLIDING",
    ]
    assert [f.name for f in specs["LateralStation"].fields] == [
        "axial_position", "y", "z", "radial", "contact_force",
    ]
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
