"""Command watchdog: what the rig does when its controller goes silent.

Measured on the *simulated* clock, so fast and lockstep runs behave the same on every run
and a controller on ``use_sim_time`` sees the timeout it configured. Armed by the first
command received, valid or refused (a node nobody commands keeps its initial commands; a
controller that sends only NaN is a controller that has failed, and its silence of *valid*
commands counts from its first message); re-armed by every valid command. ``hold`` keeps
the last commands in force (only reported); ``ramp_down``
ramps the speed command to 0 at ``ramp_rate`` (from torque mode it switches to speed mode at
the current top-drive speed first, so the drive decelerates under its speed loop).
"""

from __future__ import annotations

from enum import Enum
from typing import TYPE_CHECKING

from drill_sim.config import DriveMode

if TYPE_CHECKING:
    from drill_sim.stepping.simulator import Simulator


class WatchdogAction(str, Enum):
    HOLD = "hold"  # keep the last command
    RAMP_DOWN = "ramp_down"  # ramp the speed command to 0


class Watchdog:
    """Trips after ``timeout`` simulated seconds without a valid command (0: never), then acts."""

    def __init__(self, timeout: float, action: WatchdogAction, ramp_rate: float) -> None:
        self.timeout = timeout  # [s] of simulated time
        self.action = action
        self.ramp_rate = ramp_rate  # [rad/s²] of the speed command while ramping down
        self._last_command: float | None = None
        self.tripped = False

    @property
    def enabled(self) -> bool:
        return self.timeout > 0

    def feed(self, time: float) -> None:
        """A valid command arrived at simulated ``time``."""
        self._last_command = time
        self.tripped = False

    def arm(self, time: float) -> None:
        """A command arrived at ``time``, maybe refused: start measuring the silence if not yet started."""
        if self._last_command is None:
            self._last_command = time

    def rebase(self, offset: float) -> None:
        """The simulator was reset: keep the silence measured on the node clock."""
        if self._last_command is not None:
            self._last_command -= offset

    def update(self, sim: Simulator, time: float, elapsed: float) -> bool:
        """Call once per period of ``elapsed`` s ending at ``time``; True when it trips now."""
        if not self.enabled or self._last_command is None:
            return False
        newly = False
        if not self.tripped and time - self._last_command > self.timeout:
            self.tripped, newly = True, True
            if self.action is WatchdogAction.RAMP_DOWN and sim.commands().mode is DriveMode.TORQUE:
                speed = sim.outputs().top_drive_speed
                sim.set_speed_command(min(max(speed, 0.0), sim.config.top_drive.max_speed))
        if self.tripped and self.action is WatchdogAction.RAMP_DOWN:
            speed = sim.commands().speed
            if speed > 0:
                sim.set_speed_command(max(0.0, speed - self.ramp_rate * elapsed))
        return newly

    @property
    def state(self) -> str:
        if not self.enabled:
            return "off"
        if self._last_command is None:
            return "waiting for the first command"
        return f"TRIPPED ({self.action.value})" if self.tripped else "ok"
