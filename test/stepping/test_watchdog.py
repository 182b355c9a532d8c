"""The command watchdog: armed by the first command, trips after the timeout of silence, then acts."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from drill_sim.config import DriveMode
from drill_sim.stepping.watchdog import Watchdog, WatchdogAction


class Drive:
    """The part of a Simulator the watchdog uses: commands, the top-drive speed, the speed setter."""

    def __init__(self, mode: DriveMode = DriveMode.SPEED, speed_cmd: float = 5.0, speed: float = 4.0) -> None:
        self.mode, self.speed_cmd, self.speed = mode, speed_cmd, speed
        self.config = SimpleNamespace(top_drive=SimpleNamespace(max_speed=30.0))
        self.set_calls: list[float] = []

    def commands(self) -> SimpleNamespace:
        return SimpleNamespace(mode=self.mode, speed=self.speed_cmd)

    def outputs(self) -> SimpleNamespace:
        return SimpleNamespace(top_drive_speed=self.speed)

    def set_speed_command(self, value: float) -> None:
        self.mode, self.speed_cmd = DriveMode.SPEED, value
        self.set_calls.append(value)


def test_off_and_unarmed_watchdogs_never_act() -> None:
    off, drive = Watchdog(0.0, WatchdogAction.RAMP_DOWN, 1.0), Drive()
    off.feed(0.0)
    assert not off.update(drive, 100.0, 0.01) and off.state == "off"
    unarmed = Watchdog(0.5, WatchdogAction.RAMP_DOWN, 1.0)
    assert not unarmed.update(drive, 100.0, 0.01) and unarmed.state == "waiting for the first command"
    assert drive.set_calls == []


def test_ramp_down_trips_after_the_timeout_and_ramps_the_speed_command_to_zero() -> None:
    dog, drive = Watchdog(0.5, WatchdogAction.RAMP_DOWN, 10.0), Drive(speed_cmd=1.0)
    dog.feed(2.0)
    assert not dog.update(drive, 2.5, 0.1) and dog.state == "ok"  # exactly the timeout: not yet
    assert dog.update(drive, 2.6, 0.1) and dog.state == "TRIPPED (ramp_down)"  # trips once ...
    assert drive.speed_cmd == pytest.approx(0.0)  # ... and ramps at 10 rad/s² over the 0.1 s period
    drive.speed_cmd = 0.5
    assert not dog.update(drive, 2.62, 0.02)  # still tripped: not newly
    assert drive.speed_cmd == pytest.approx(0.3)
    dog.update(drive, 2.8, 0.18)
    assert drive.speed_cmd == 0.0  # never below zero
    calls = len(drive.set_calls)
    dog.update(drive, 2.9, 0.1)
    assert len(drive.set_calls) == calls  # at zero: nothing more to command


def test_from_torque_mode_it_switches_to_the_speed_loop_at_the_current_speed() -> None:
    dog, drive = Watchdog(0.5, WatchdogAction.RAMP_DOWN, 1.0), Drive(mode=DriveMode.TORQUE, speed=40.0)
    dog.feed(0.0)
    assert dog.update(drive, 1.0, 0.01)
    assert drive.set_calls[0] == 30.0  # the current 40 rad/s, clamped to top_drive.max_speed
    assert drive.mode is DriveMode.SPEED and drive.speed_cmd == pytest.approx(30.0 - 0.01)


def test_hold_only_reports_and_a_command_rearms_it() -> None:
    dog, drive = Watchdog(0.5, WatchdogAction.HOLD, 1.0), Drive(mode=DriveMode.TORQUE)
    dog.feed(0.0)
    assert dog.update(drive, 0.6, 0.1) and dog.state == "TRIPPED (hold)"
    assert drive.set_calls == [] and drive.mode is DriveMode.TORQUE
    dog.feed(0.7)
    assert dog.state == "ok" and not dog.update(drive, 1.1, 0.1)
    assert dog.update(drive, 1.3, 0.1)  # silent again for more than 0.5 s
