"""Command schedules: parsing, evaluation (holds, ramps, mode switches) and every refusal."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from rigs import ROOT

from drill_sim.config import load
from drill_sim.errors import ScheduleError
from drill_sim.stepping.schedule import Schedule


def _schedule(tmp_path: Path, text: str, name: str = "s.yaml") -> Schedule:
    path = tmp_path / name
    path.write_text(text)
    return Schedule.load(path)


def test_brief_example_holds_ramps_and_switches_mode(tmp_path: Path) -> None:
    s = _schedule(tmp_path, """
commands:
  - {time: 0, top_drive_speed: 3.0, hook_load: 950000}
  - {time: 20, top_drive_speed: 6.0, ramp: true}
  - {time: 40, top_drive_torque: 20000}
""")
    assert s.commands_at(0.0) == {"top_drive_speed": 3.0, "hook_load": 950000.0}
    assert s.commands_at(10.0)["top_drive_speed"] == pytest.approx(4.5)
    assert s.commands_at(20.0)["top_drive_speed"] == 6.0
    assert s.commands_at(30.0) == {"top_drive_speed": 6.0, "hook_load": 950000.0}
    assert s.commands_at(40.0) == {"top_drive_torque": 20000.0, "hook_load": 950000.0}
    assert s.commands_at(1e6) == {"top_drive_torque": 20000.0, "hook_load": 950000.0}
    assert s.end_time == 40.0


def test_before_first_entry_nothing_is_commanded(tmp_path: Path) -> None:
    s = _schedule(tmp_path, "commands:\n  - {time: 5, hook_load: 1.0}\n  - {time: 7, top_drive_rpm: 60}\n")
    assert s.commands_at(0.0) == {}
    assert s.commands_at(6.0) == {"hook_load": 1.0}
    assert s.commands_at(7.0)["top_drive_speed"] == pytest.approx(2 * math.pi)


def test_step_without_ramp_and_ramp_per_channel(tmp_path: Path) -> None:
    s = _schedule(tmp_path, """
commands:
  - {time: 0, top_drive_speed: 2.0, hook_load: 100}
  - {time: 10, hook_load: 200, ramp: true}
  - {time: 20, top_drive_speed: 4.0}
""")
    # the speed holds 2.0 until its next entry (no ramp), while the hook load ramps 0..10 s
    assert s.commands_at(19.999)["top_drive_speed"] == 2.0
    assert s.commands_at(20.0)["top_drive_speed"] == 4.0
    assert s.commands_at(2.5)["hook_load"] == pytest.approx(125.0)
    assert s.commands_at(15.0)["hook_load"] == 200.0


def test_rpm_ramps_to_speed(tmp_path: Path) -> None:
    s = _schedule(tmp_path, "commands:\n  - {time: 0, top_drive_rpm: 30}\n  - {time: 10, top_drive_rpm: 90, ramp: true}\n")
    assert s.commands_at(5.0)["top_drive_speed"] == pytest.approx(60 * 2 * math.pi / 60)


def test_csv(tmp_path: Path) -> None:
    s = _schedule(tmp_path, "time,top_drive_speed,hook_load,ramp\n0,3,950000,\n20,6,,true\n", "s.csv")
    assert s.commands_at(10.0) == {"top_drive_speed": pytest.approx(4.5), "hook_load": 950000.0}


def test_empty_schedule_commands_nothing() -> None:
    assert not Schedule()
    assert Schedule().commands_at(3.0) == {}
    assert not Schedule.from_entries([])


def test_shipped_schedules_load_and_fit_the_default_rig() -> None:
    config = load(ROOT / "config/default.yaml")
    for name in ("rpm_ramp", "wob_step"):
        s = Schedule.load(ROOT / "config/schedules" / f"{name}.yaml")
        s.check_against(config)
        assert s


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("commands:\n  - {time: 0, top_drive_sped: 3}\n", r"commands\[0\]\.top_drive_sped: unknown key"),
        ("commands:\n  - {time: 0, top_drive_speed: fast}\n", r"commands\[0\]\.top_drive_speed: 'fast' is not a number"),
        ("commands:\n  - {time: 0, hook_load: true}\n", r"commands\[0\]\.hook_load: True is not a number"),
        ("commands:\n  - {time: 0, top_drive_speed: .nan}\n", r"commands\[0\]\.top_drive_speed: nan is not finite"),
        ("commands:\n  - {time: 0, hook_load: .inf}\n", r"commands\[0\]\.hook_load: inf is not finite"),
        ("commands:\n  - {time: .nan, hook_load: 1}\n", r"commands\[0\]\.time: nan is not finite"),
        ("commands:\n  - {time: 0, top_drive_speed: -1}\n", r"commands\[0\]\.top_drive_speed: -1 rad/s is negative"),
        ("commands:\n  - {time: 0, top_drive_rpm: -1}\n", r"commands\[0\]\.top_drive_rpm: -1 rev/min is negative"),
        ("commands:\n  - {time: 0, hook_load: -5}\n", r"commands\[0\]\.hook_load: -5 N is negative"),
        ("commands:\n  - {time: 5, hook_load: 1}\n  - {time: 5, hook_load: 2}\n", r"commands\[1\]\.time: 5 s is not after"),
        ("commands:\n  - {time: 5, hook_load: 1}\n  - {time: 2, hook_load: 2}\n", r"commands\[1\]\.time: 2 s is not after"),
        ("commands:\n  - {time: -1, hook_load: 1}\n", r"commands\[0\]\.time: -1 s is negative"),
        ("commands:\n  - {hook_load: 1}\n", r"commands\[0\]\.time: missing"),
        ("commands:\n  - {time: 0}\n", r"commands\[0\]: sets no channel"),
        ("commands:\n  - {time: 0, hook_load: 1, ramp: yes please}\n", r"commands\[0\]\.ramp: 'yes please' is not true or false"),
        ("commands:\n  - {time: 0, top_drive_speed: 1, top_drive_torque: 2}\n", r"commands\[0\]\.top_drive_torque: conflicts with top_drive_speed"),
        ("commands:\n  - {time: 3, hook_load: 1, ramp: true}\n", r"commands\[0\]\.ramp: no earlier hook_load"),
        ("commands:\n  - {time: 0, top_drive_torque: 1}\n  - {time: 3, top_drive_speed: 1, ramp: true}\n",
         r"commands\[1\]\.ramp: cannot ramp from top_drive_torque"),
        ("commands:\n  - 7\n", r"commands\[0\]: an entry must be a mapping"),
        ("commands: 3\n", r"commands must be a list"),
        ("steps: []\n", r"expected a mapping with the single key 'commands'"),
        ("commands: [\n", r"not valid YAML at line"),
    ],
)
def test_refusals_name_entry_and_key(tmp_path: Path, text: str, match: str) -> None:
    with pytest.raises(ScheduleError, match=match) as info:
        _schedule(tmp_path, text)
    assert "\n" not in str(info.value)
    assert str(tmp_path / "s.yaml") in str(info.value)


def test_csv_refusals(tmp_path: Path) -> None:
    with pytest.raises(ScheduleError, match=r"commands\[1\]\.hook_load: 'heavy' is not a number"):
        _schedule(tmp_path, "time,hook_load\n0,1\n1,heavy\n", "s.csv")
    with pytest.raises(ScheduleError, match=r"commands\[0\]\.wobble: unknown key"):
        _schedule(tmp_path, "time,hook_load,wobble\n0,1,\n", "s.csv")


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ScheduleError, match=r"nope\.yaml: schedule file not found"):
        Schedule.load(tmp_path / "nope.yaml")


def test_limits_of_the_rig_are_checked_before_a_run() -> None:
    config = load(None)
    fast = Schedule.from_entries([{"time": 0, "top_drive_speed": 1.0}, {"time": 1, "top_drive_speed": 99.0}])
    with pytest.raises(ScheduleError, match=r"commands\[1\]\.top_drive_speed: 99 rad/s exceeds top_drive.max_speed"):
        fast.check_against(config)
    strong = Schedule.from_entries([{"time": 0, "top_drive_torque": -1e6}])
    with pytest.raises(ScheduleError, match=r"commands\[0\]\.top_drive_torque: -1e\+06 N·m exceeds"):
        strong.check_against(config)


def test_steady_tells_when_a_run_may_step_through_in_one_go() -> None:
    schedule = Schedule.from_entries([
        {"time": 0.0, "top_drive_speed": 3.0},
        {"time": 10.0, "top_drive_speed": 6.0, "ramp": True},
        {"time": 20.0, "hook_load": 900e3},
    ])
    assert not schedule.steady(0.0, 1.0)  # ramping toward the 10 s entry
    assert schedule.steady(10.0, 19.9)
    assert not schedule.steady(19.5, 20.0)  # the hook-load entry at 20 s
    assert schedule.steady(20.0, 1e9)
    assert Schedule().steady(0.0, 1e9)


@pytest.mark.parametrize(("entry", "needle"), [
    ({"time": 0.0, "wob": 1e5, "hook_load": 9e5}, "commands[0].wob: conflicts with hook_load"),
    ({"time": 0.0, "wob": -1.0}, "commands[0].wob: -1 N is negative"),
    ({"time": 0.0, "wob": "heavy"}, "commands[0].wob: 'heavy' is not a number"),
])
def test_a_bad_wob_entry_is_one_line(entry, needle) -> None:
    with pytest.raises(ScheduleError) as info:
        Schedule.from_entries([entry])
    assert needle in str(info.value) and "\n" not in str(info.value)


def test_wob_and_hook_load_share_the_hoist_track() -> None:
    s = Schedule.from_entries([{"time": 0.0, "hook_load": 9e5}, {"time": 2.0, "wob": 1.2e5}, {"time": 4.0, "hook_load": 9.2e5}])
    assert s.commands_at(1.0) == {"hook_load": 9e5}
    assert s.commands_at(3.0) == {"wob": 1.2e5}
    assert s.commands_at(5.0) == {"hook_load": 9.2e5}
