"""Hook-load limits: what the hook may be asked to carry, and why a command is refused.

The hook holds the vertical part of the string: at a hook load equal to its buoyed weight
W_v the bit leaves bottom (WOB = W_v - HL plus flow drag). Pulling harder is an *overpull*,
as when working a stuck string free; the model allows it up to the buoyed weight of the whole
string (vertical part plus the horizontal section, W_b), since nothing on a rig pulls harder
on purpose and beyond that the model would only accelerate the string out of the hole (it
has no travelling-block stroke, no pipe handling). The rig's own rating
``top_drive.max_hook_load`` caps both. A command or initial hook load above the lower of the
two is **refused** (not clamped), like every other out-of-limit command: the refusal is
logged, counted and recorded, and the last valid command stays in force, so a controller's
bug shows instead of being hidden by a silent clamp.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from drill_sim.config import Config
from drill_sim.errors import CommandError
from drill_sim.physics.model import DrillstringModel


@dataclass(frozen=True)
class HookLoadLimits:
    lift_off: float  # W_v [N]: hook load at which the bit leaves bottom
    string_weight: float  # W_b [N]: buoyed weight of the whole string (vertical + horizontal)
    capacity: float  # top_drive.max_hook_load [N]

    @property
    def maximum(self) -> float:
        """Largest hook load accepted [N]."""
        return min(self.capacity, self.lift_off + self.string_weight)

    def reason(self) -> str:
        if self.capacity <= self.lift_off + self.string_weight:
            return f"the rig capacity top_drive.max_hook_load {self.capacity:.4g} N"
        return (f"lift-off {self.lift_off:.4g} N plus the string's buoyed weight {self.string_weight:.4g} N; "
                "more would only pull the string out of the hole")

    def check(self, value: float, name: str = "hook_load_cmd", error: type[Exception] = CommandError) -> float:
        """``value`` as a float if it is a finite hook load in [0, maximum], else ``error`` naming the limit."""
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise error(f"{name}: {value!r} is not a number") from None
        if not math.isfinite(number):
            raise error(f"{name}: {number} is not finite")
        if number < 0.0:
            raise error(f"{name}: {number:g} N is negative")
        if number > self.maximum:
            raise error(f"{name}: {number:.4g} N is above the {self.maximum:.4g} N limit ({self.reason()})")
        return number


def hook_load_limits(config: Config, model: DrillstringModel) -> HookLoadLimits:
    """The limits of the rig ``config`` meshed as ``model`` (buoyed weights from the model's own loads)."""
    horizontal = float(model.node_buoyed_weight.sum())
    return HookLoadLimits(lift_off=float(model.vertical_weight),
                          string_weight=float(model.vertical_weight) + max(horizontal, 0.0),
                          capacity=config.top_drive.max_hook_load)
