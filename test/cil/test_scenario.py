"""Scenario files: the stock ones load; every bad key or value is one ScenarioError naming it."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rigs import ROOT

from drill_sim.cil import Scenario, ScenarioError
from drill_sim.errors import ConfigError, DrillSimError, ScheduleError

SCENARIOS = sorted((ROOT / "config" / "scenarios").glob("*.yaml"))


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_stock_scenarios_load_on_the_default_rig(path: Path) -> None:
    sc = Scenario.load(path)
    assert sc.config_path == ROOT / "config" / "default.yaml"
    assert sc.duration > sc.score_from >= 0 and sc.description
    assert sc.config().sections[0].length == 1200.0  # the scenarios' 1.5 km string


def test_formation_changes_and_setpoints(tmp_path: Path) -> None:
    path = tmp_path / "s.yaml"
    path.write_text("duration: 20\ncommands:\n  - {time: 0, top_drive_rpm: 60}\n  - {time: 10, hook_load: 9.0e+5}\n"
                    "formation:\n  - {time: 15, set: {bit.rgd.contact_strength: 1.2e8}}\n"
                    "  - {time: 5, set: {contact.kinetic_friction: 0.2}}\n")
    sc = Scenario.load(path)
    assert sc.config_path is None and sc.score_from == 0.0
    assert sc.formation == [(5.0, {"contact.kinetic_friction": 0.2}), (15.0, {"bit.rgd.contact_strength": 1.2e8})]
    assert sc.setpoint(-1.0) == 0.0 and sc.setpoint(3.0) == pytest.approx(6.2832, rel=1e-4)


@pytest.mark.parametrize(
    ("text", "error", "message"),
    [
        ("[1, 2]\n", ScenarioError, "a scenario is a mapping"),
        ("duraton: 5\n", ScenarioError, "unknown key\\(s\\) duraton"),
        ("duration: 0\n", ScenarioError, "duration: 0 must be a finite number > 0"),
        ("duration: .inf\n", ScenarioError, "duration: inf must be a finite number > 0"),
        ("score_from: -1\n", ScenarioError, "score_from: -1 must be a finite number >= 0"),
        ("duration: ten\n", ScenarioError, "duration: 'ten' is not a number"),
        ("set: sections.0.length=1200\n", ScenarioError, "set: expected a list of key=value strings"),
        ("set: [sections.0.length=-5]\n", ConfigError, "sections\\[0\\]\\.length: Input should be greater than 0"),
        ("commands:\n  - {time: 0, top_drive_torque: 5000}\n", ScenarioError, "the controller commands the drive"),
        ("commands:\n  - {time: 0, top_drive_sped: 3}\n", ScheduleError, "commands\\[0\\]\\.top_drive_sped"),
        ("formation: {time: 5}\n", ScenarioError, "formation: expected a list"),
        ("formation:\n  - {time: 5}\n", ScenarioError, "formation\\[0\\]: expected \\{time: T, set"),
        ("formation:\n  - {time: 5, set: {bit.radius: big}}\n", ScenarioError,
         "formation\\[0\\]\\.set\\.bit\\.radius: 'big' is not a number"),
        ("formation:\n  - {time: -5, set: {bit.radius: 0.1}}\n", ScenarioError, "formation\\[0\\]\\.time: -5"),
        ("duration: [5\n", ScenarioError, "not valid YAML at line"),
    ],
)
def test_bad_scenarios_are_refused_with_one_line_naming_the_key(tmp_path: Path, text: str, error: type,
                                                                message: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(error, match=message) as caught:
        Scenario.load(path)
    assert "\n" not in str(caught.value) and str(path) in str(caught.value) or error is ConfigError


def test_a_missing_file_is_named(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="nope.yaml: scenario file not found"):
        Scenario.load(tmp_path / "nope.yaml")


@settings(max_examples=40, deadline=None)
@given(st.dictionaries(st.sampled_from(["description", "duration", "score_from", "set", "formation", "commands"]),
                       st.one_of(st.none(), st.booleans(), st.integers(-10, 10), st.floats(allow_nan=True),
                                 st.text(max_size=8), st.lists(st.integers(), max_size=3),
                                 st.dictionaries(st.text(max_size=4), st.integers(), max_size=2)), max_size=4))
def test_hostile_scenarios_load_or_fail_as_a_drill_sim_error(tmp_path_factory: pytest.TempPathFactory,
                                                             data: dict[str, object]) -> None:
    import yaml

    path = tmp_path_factory.getbasetemp() / "hostile-scenario.yaml"
    path.write_text(yaml.safe_dump(data))
    try:
        Scenario.load(path)
    except DrillSimError as err:
        assert "\n" not in str(err)
