"""The WOB set-point: statics starts at it, the autodriller holds it while drilling."""

from __future__ import annotations

import math

import pytest

from drill_sim import config
from drill_sim.errors import CommandError, StaticsError
from drill_sim.stepping.simulator import Simulator


def test_initial_wob_sets_the_hook_load_that_gives_it() -> None:
    sim = Simulator(config.load("config/default.yaml", ["top_drive.initial_wob=80000"]))
    assert sim.equilibrium.wob == pytest.approx(80e3, rel=1e-6)
    reference = Simulator(config.load("config/default.yaml"))
    # on bottom, friction-free statics: one newton less hook load is one newton more WOB
    assert sim.equilibrium.hook_load == pytest.approx(reference.equilibrium.hook_load + reference.equilibrium.wob - 80e3,
                                                      rel=1e-9)
    sim.advance(0.5)
    assert sim.outputs().wob == pytest.approx(80e3, rel=0.02)


def test_autodriller_moves_the_hook_load_to_a_new_wob_and_holds_it_drilling() -> None:
    sim = Simulator(config.load("config/default.yaml", ["top_drive.initial_speed_cmd=12"]))
    sim.advance(5.0)
    sim.set_wob_command(100e3)
    assert sim.commands().wob_cmd == 100e3
    hook_before = sim.outputs().hook_load
    wobs = []
    for _ in range(25):
        sim.advance(1.0)
        wobs.append(sim.outputs().wob)
    late = wobs[-10:]
    mean = sum(late) / len(late)
    assert mean == pytest.approx(100e3, rel=0.05), wobs
    assert sim.outputs().hook_load > hook_before  # the bit was too heavy: the hook took load up


def test_a_hook_load_command_switches_the_autodriller_off() -> None:
    sim = Simulator(config.load("config/default.yaml", ["top_drive.initial_wob=120000"]))
    assert sim.commands().wob_cmd == 120e3
    sim.set_hook_load_command(900e3)
    assert sim.commands().wob_cmd is None and sim.commands().hook_load_cmd == 900e3


@pytest.mark.parametrize("value", [math.nan, -1.0, math.inf, "heavy"])
def test_a_bad_wob_command_is_refused(value) -> None:
    sim = Simulator(config.load(None, ["sections.0.length=200"]))
    with pytest.raises(CommandError, match="wob_cmd"):
        sim.set_wob_command(value)


def test_an_initial_wob_beyond_what_the_string_pushes_is_a_one_line_error() -> None:
    with pytest.raises(StaticsError, match="initial_wob"):
        Simulator(config.load("config/default.yaml", ["top_drive.initial_wob=5e7"]))


def test_a_schedule_wob_entry_drives_the_autodriller_and_is_recorded(tmp_path) -> None:
    """The ``wob`` schedule channel: the hoist's alternative to ``hook_load``, recorded on /wob_cmd."""
    from drill_sim.io.reader import read_bag
    from drill_sim.io.recorder import BagRecorder
    from drill_sim.io.sink import BagSink
    from drill_sim.stepping.run import run_headless
    from drill_sim.stepping.schedule import Schedule

    # turning: a string at rest on the wall is held by its static friction and the hook cannot move the bit
    sim = Simulator(config.load(None, ["sections.0.length=200", "top_drive.initial_speed_cmd=6"]))
    target = sim.equilibrium.wob - 15e3
    schedule = Schedule.from_entries([{"time": 1.0, "wob": target}, {"time": 14.0, "hook_load": 9.5e5}])
    sink = BagSink(BagRecorder(tmp_path / "wob.mcap"))
    result = run_headless(sim, 15.0, schedule, sink, progress=False)
    held = result.samples.wob[(result.samples.time > 10.0) & (result.samples.time < 14.0)]
    assert held.mean() == pytest.approx(target, rel=0.05)
    assert sim.commands().wob_cmd is None  # the hook-load entry at 9 s ended it
    wob_cmd = read_bag(sink.directory, ["wob_cmd"])["wob_cmd"]
    assert [round(v) for v in wob_cmd.fields["data"]] == [round(target)]


def test_the_autodriller_stays_within_the_hook_load_limit() -> None:
    """A WOB the hoist cannot take off (the string at rest, held by the wall's static friction)
    winds the hook load up to the limit a command has, and no further."""
    sim = Simulator(config.load(None, ["sections.0.length=200", "top_drive.max_hook_load=1.0e6",
                                       "top_drive.hook_load_rate=5e5"]))
    sim.set_wob_command(1e3)
    sim.advance(6.0)
    assert sim.commands().hook_load == pytest.approx(sim.hook_limits.maximum, rel=1e-9)
    assert sim.hook_limits.maximum == 1.0e6
