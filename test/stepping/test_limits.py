"""Command limits: hook load within the string's weight and the rig's capacity; hostile command streams."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drill_sim import config
from drill_sim.errors import CommandError, ConfigError, ScheduleError
from drill_sim.stepping.run import run_headless
from drill_sim.stepping.schedule import Schedule
from drill_sim.stepping.simulator import Simulator

SHORT = ["sections.0.length=200"]


@pytest.fixture(scope="module")
def sim() -> Simulator:
    return Simulator(config.load(None, SHORT))


def test_hook_load_limit_is_lift_off_plus_the_strings_buoyed_weight(sim: Simulator) -> None:
    limits = sim.hook_limits
    model = sim.model
    assert limits.lift_off == pytest.approx(model.vertical_weight)
    assert limits.string_weight == pytest.approx(model.vertical_weight + model.node_buoyed_weight.sum())
    assert limits.maximum == pytest.approx(min(4.45e6, limits.lift_off + limits.string_weight))
    sim.set_hook_load_command(limits.maximum)  # at the limit: accepted
    assert sim.commands().hook_load_cmd == limits.maximum
    with pytest.raises(CommandError, match=r"hook_load_cmd: 1e\+30 N is above the .* N limit \(lift-off .* plus the "
                                           r"string's buoyed weight"):
        sim.set_hook_load_command(1e30)
    assert sim.commands().hook_load_cmd == limits.maximum  # the last valid command stays


def test_the_rig_capacity_caps_the_hook_load() -> None:
    small = Simulator(config.load(None, [*SHORT, "top_drive.max_hook_load=1e6"]))
    assert small.hook_limits.maximum == 1e6
    with pytest.raises(CommandError, match=r"limit \(the rig capacity top_drive\.max_hook_load 1e\+06 N\)"):
        small.set_hook_load_command(1.1e6)


def test_an_initial_hook_load_above_the_string_limit_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match=r"top_drive\.initial_hook_load: .* N is above the"):
        Simulator(config.load(None, [*SHORT, "top_drive.initial_hook_load=4.4e6"]))


def test_a_schedule_beyond_the_hook_limit_fails_before_the_run(sim: Simulator) -> None:
    schedule = Schedule.from_entries([{"time": 0, "hook_load": 9.5e5}, {"time": 100, "hook_load": 4e6}], "s.yaml")
    with pytest.raises(ScheduleError, match=r"s\.yaml: commands\[1\]\.hook_load: 4e\+06 N is above"):
        run_headless(sim, 0.1, schedule, progress=False)
    beyond_rig = Schedule.from_entries([{"time": 0, "hook_load": 5e6}], "s.yaml")
    with pytest.raises(ScheduleError, match="exceeds top_drive.max_hook_load"):
        beyond_rig.check_against(sim.config)


COMMAND = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, 5e-324, 1e300, 30.0, 30.000001, 6e4, -6e4, 6.0000001e4, 4.45e6]),
)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["speed", "torque", "hook"]), COMMAND), min_size=1, max_size=12))
def test_any_command_stream_is_refused_or_applied_and_the_rig_keeps_stepping(sim: Simulator, stream) -> None:
    setters = {"speed": sim.set_speed_command, "torque": sim.set_torque_command, "hook": sim.set_hook_load_command}
    td = sim.config.top_drive
    for channel, value in stream:
        before = sim.commands()
        try:
            setters[channel](value)
        except CommandError as err:
            assert "\n" not in str(err)
            assert sim.commands() == before  # a refusal changes nothing
        c = sim.commands()
        assert 0.0 <= c.speed <= td.max_speed and abs(c.torque) <= td.max_torque
        assert 0.0 <= c.hook_load_cmd <= sim.hook_limits.maximum
        sim.advance(2 * sim.dt)
    out = sim.outputs()
    assert all(math.isfinite(v) for v in (out.bit_speed, out.wob, out.tob, out.hook_load))
