"""Parameters that change in the field change mid-run; others are refused and change nothing."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rigs import SHORT

from drill_sim import config
from drill_sim.errors import ConfigError
from drill_sim.stepping.simulator import Simulator



@pytest.fixture
def sim() -> Simulator:
    return Simulator(config.load(None, [*SHORT, "top_drive.initial_speed_cmd=6"]))


def test_harder_rock_drills_slower_at_the_same_weight() -> None:
    """Doubling ε mid-run halves the depth of cut the same WOB buys (RGD: W_c = ζ ε a d), so the ROP."""
    cfg = config.load(None, [*SHORT, "top_drive.initial_speed_cmd=6"])
    soft, hard = Simulator(cfg), Simulator(cfg)
    for rig in (soft, hard):
        rig.advance(3.0)
    hard.retune({"bit.rgd.intrinsic_specific_energy": 2 * cfg.bit.rgd.intrinsic_specific_energy})
    assert hard.config.bit.rgd.intrinsic_specific_energy == 2 * cfg.bit.rgd.intrinsic_specific_energy
    rop = {id(soft): [], id(hard): []}
    wob = {id(soft): [], id(hard): []}
    for _ in range(300):
        for rig in (soft, hard):
            rig.advance(0.01)
            rop[id(rig)].append(rig.outputs().rop)
            wob[id(rig)].append(rig.outputs().wob)
    assert np.mean(rop[id(hard)]) < 0.75 * np.mean(rop[id(soft)])
    assert np.mean(wob[id(hard)]) == pytest.approx(np.mean(wob[id(soft)]), rel=0.15)


def buoyed_weight(cfg: config.Config) -> float:
    """g Σ L (ρ_s A_s + ρ_f A_i − ρ_f A_o) of the horizontal string [N]: steel plus bore mud less displaced mud."""
    rho_f = cfg.mud.density
    return cfg.well.gravity * sum(
        s.length * (cfg.material.density * math.pi / 4 * (s.outer_diameter**2 - s.inner_diameter**2)
                    - rho_f * math.pi / 4 * s.outer_diameter**2 + rho_f * math.pi / 4 * s.inner_diameter**2)
        for s in cfg.sections)


def test_heavier_mud_rebuilds_the_model_and_keeps_the_state(sim: Simulator) -> None:
    sim.advance(1.0)
    time, q, v = sim.time, sim.state.q.copy(), sim.state.v.copy()
    assert sim.model.node_buoyed_weight.sum() == pytest.approx(buoyed_weight(sim.config), rel=1e-9)
    sim.retune(["mud.density=1500"])
    assert sim.time == time
    np.testing.assert_array_equal(sim.state.q, q)  # the string is where it was ...
    np.testing.assert_array_equal(sim.state.v, v)
    assert sim.model.node_buoyed_weight.sum() == pytest.approx(buoyed_weight(sim.config), rel=1e-9)  # ... lighter
    sim.advance(0.5)
    sim.reset()  # the initial equilibrium now under the new mud
    assert sim.time == 0.0 and sim.config.mud.density == 1500


@pytest.mark.parametrize(
    ("update", "message"),
    [
        (["mesh.max_element_length=5"], r"mesh\.max_element_length: cannot change during a run"),
        (["contact.kinetic_friction=-1"], r"contact\.kinetic_friction: Input should be greater than or equal to 0"),
        (["contact.static_friction=0.1"], r"static_friction 0\.1 must be >= kinetic_friction"),
        (["bit.rgd.nonsense=1"], r"bit\.rgd\.nonsense: unknown key"),
    ],
)
def test_bad_updates_are_refused_and_change_nothing(sim: Simulator, update: list[str], message: str) -> None:
    twin = Simulator(sim.config)  # the same rig, never asked to change
    sim.advance(0.2)
    twin.advance(0.2)
    before = sim.config
    with pytest.raises(ConfigError, match=message):
        sim.retune(update)
    assert sim.config is before
    sim.advance(0.3)
    twin.advance(0.3)
    np.testing.assert_array_equal(sim.state.q, twin.state.q)  # refused: the run goes on exactly as without it
    np.testing.assert_array_equal(sim.state.v, twin.state.v)
    assert sim.outputs().tob == twin.outputs().tob
