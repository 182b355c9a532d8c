"""The output sample is declared once: the interface package's .msg files must agree with it.

:class:`~drill_sim.outputs.Outputs` and :class:`~drill_sim.outputs.LateralStations` are the
source; the recorder, the reader, the ROS node and the in-memory samples derive their field
lists from them. ``msg_defs/msg`` is the one place they are written again (ROS needs a .msg
file), so this is the one test that the two say the same.
"""

from __future__ import annotations

import re
import typing
from pathlib import Path

from rigs import ROOT

from drill_sim.outputs import FIELD_DTYPES, SCALAR_FIELDS, STATION_FIELDS, BitRegime, Outputs

MSG = ROOT / "msg_defs" / "msg"
_FIELD = re.compile(r"^(?P<type>[\w/\[\]]+)\s+(?P<name>\w+)\s*(#.*)?$")
_CONSTANT = re.compile(r"^(?P<type>\w+)\s+(?P<name>[A-Z][A-Z0-9_]*)\s*=\s*(?P<value>\S+)\s*(#.*)?$")
_MSG_TYPE = {"float64": float, "uint8": BitRegime, "bool": bool}


def parse_msg(path: Path) -> tuple[list[tuple[str, str]], dict[str, int]]:
    """(fields as (type, name), constants as name -> value) of a .msg file."""
    fields, constants = [], {}
    for raw in path.read_text(encoding="utf-8").splitlines():
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if (constant := _CONSTANT.match(line)) is not None:
            constants[constant["name"]] = int(constant["value"])
        elif (field := _FIELD.match(line)) is not None:
            fields.append((field["type"], field["name"]))
        else:
            raise AssertionError(f"{path.name}: cannot read line {raw!r}")
    return fields, constants


def test_msg_definitions_agree_with_the_output_sample() -> None:
    fields, constants = parse_msg(MSG / "DrillState.msg")
    assert fields[0] == ("std_msgs/Header", "header")  # the stamp carries Outputs.time
    assert [name for _, name in fields[1:]] == list(SCALAR_FIELDS)
    hints = typing.get_type_hints(Outputs)
    for kind, name in fields[1:]:
        assert _MSG_TYPE[kind] is hints[name], f"DrillState.{name}: {kind} in the .msg, {hints[name]} in Outputs"
    assert constants == {f"REGIME_{regime.name}": regime.value for regime in BitRegime}
    assert set(FIELD_DTYPES) == {"time", *SCALAR_FIELDS}

    station, station_constants = parse_msg(MSG / "LateralStation.msg")
    assert station == [("float64", name) for name in STATION_FIELDS] and not station_constants  # one value a station
    state, _ = parse_msg(MSG / "LateralState.msg")
    assert state == [("std_msgs/Header", "header"), ("LateralStation[]", "stations")]
