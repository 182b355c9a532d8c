"""The run starts in equilibrium: what statics gives is what the first seconds hold."""

from __future__ import annotations

import pytest

from drill_sim import config
from drill_sim.stepping.simulator import Simulator


@pytest.mark.parametrize("speed", [0.0, 3.0])
def test_wob_at_the_start_is_the_static_wob(speed: float) -> None:
    """Within 2 % over the first second, turning or not (the drive winds the string up first).

    Regression: the initial state lost the RGD pre-history slope, so the bit unloaded at the
    first step and the WOB settled 18 % low (150 → 123 kN on the default rig).
    """
    sim = Simulator(config.load("config/default.yaml", [f"top_drive.initial_speed_cmd={speed}"]))
    static = sim.equilibrium.wob
    lowest = highest = static
    for _ in range(20):
        sim.advance(0.05)
        wob = sim.outputs().wob
        lowest, highest = min(lowest, wob), max(highest, wob)
    assert lowest > 0.98 * static and highest < 1.02 * static, (lowest, highest, static)


def test_velocity_weakening_bit_starts_at_its_static_load() -> None:
    sim = Simulator(config.load("config/default.yaml", ["bit.law=velocity_weakening"]))
    static = sim.equilibrium.wob
    sim.advance(0.5)
    assert sim.outputs().wob == pytest.approx(static, rel=0.02)
