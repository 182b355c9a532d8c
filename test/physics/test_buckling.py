"""Buckling: solver failures that a compressed string causes name that cause."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drill_sim import config
from drill_sim.errors import SolverError, StaticsError
from drill_sim.physics import buckling
from drill_sim.physics.model import build_model
from drill_sim.stepping.simulator import Simulator


def slender_rod(uniform_string, vertical_length: float):
    """100 m of 20/10 mm steel rod on the wall, pushed by a lumped vertical string."""
    return uniform_string(100.0, od=0.02, id_=0.01, element=5.0,
                          well={"vertical_length": vertical_length, "gravity": 9.81},
                          top_drive={"initial_speed_cmd": 2.0})


def test_dawson_paslay_and_euler_loads_of_a_pipe_on_the_wall(make_uniform_string) -> None:
    model = build_model(slender_rod(make_uniform_string, 10.0))
    section = model.sections[0]
    ei = section.bending_stiffness
    w = 9.81 * section.mass_per_length  # no mud
    r = model.node_clearance[1]
    sinusoidal = 2.0 * math.sqrt(ei * w / r)  # Dawson & Paslay (1984), horizontal hole
    span = math.pi**2 * ei / 5.0**2
    assert span < sinusoidal  # for this rod a 5 m span goes first
    result = buckling.check(model, np.full(model.element_length.size, -0.9 * span))
    assert not result.buckled and result.load == pytest.approx(span, rel=1e-9)
    result = buckling.check(model, np.full(model.element_length.size, -1.1 * span))
    assert result.buckled and result.mode == "Euler of a mesh span"
    assert result.longest_stable_span == pytest.approx(5.0 / math.sqrt(1.1), rel=1e-9)


def test_helical_load_is_root_two_above_sinusoidal(make_uniform_string) -> None:
    model = build_model(config.with_overrides(slender_rod(make_uniform_string, 10.0), ["mesh.max_element_length=0.5"]))
    section = model.sections[0]
    sinusoidal = 2.0 * math.sqrt(section.bending_stiffness * 9.81 * section.mass_per_length / model.node_clearance[1])
    below = buckling.check(model, np.full(model.element_length.size, -1.2 * sinusoidal))
    above = buckling.check(model, np.full(model.element_length.size, -1.5 * sinusoidal))
    assert below.mode == "sinusoidal" and below.load == pytest.approx(sinusoidal, rel=1e-6)
    assert above.mode == "helical" and above.load == pytest.approx(math.sqrt(2.0) * sinusoidal, rel=1e-6)


def pushed_rod(uniform_string):
    """The slender rod, frictionless, at rest under a light push (W_v - HL₀ = 1 % of W_v, below
    its Euler span load): statics holds it; dropping the hook load then pushes it with the whole
    vertical weight (18 kN, 30x the span's Euler load) within half a second."""
    cfg = config.with_overrides(slender_rod(uniform_string, 1000.0),
                                ["contact.static_friction=0", "contact.kinetic_friction=0"])
    vertical = build_model(cfg).vertical_weight
    sim = Simulator(config.with_overrides(cfg, {"top_drive.initial_hook_load": 0.99 * vertical}))
    sim.set_hook_load_command(0.0)
    return sim


def test_a_step_that_fails_under_buckling_says_so_and_keeps_the_last_good_state(make_uniform_string) -> None:
    sim = pushed_rod(make_uniform_string)
    with pytest.raises(SolverError, match="buckled") as info:
        sim.advance(2.0)
    assert "reduce solver.time_step" not in str(info.value)
    assert 0.0 < sim.time < 2.0 and np.all(np.isfinite(sim.state.q))


def test_a_diverging_trial_is_a_solver_failure_not_an_arithmetic_error(make_uniform_string) -> None:
    """A Newton iteration that runs into a division by zero or NaN is a stalled step (retried,
    halved, then a SolverError), never a ZeroDivisionError out of a kernel (drill_sim._jit)."""
    sim = pushed_rod(make_uniform_string)
    with pytest.raises(SolverError):
        sim.advance(2.0)
    assert np.all(np.isfinite(sim.state.q))


def test_a_rod_pushed_past_its_span_load_at_rest_is_refused_at_the_start(make_uniform_string) -> None:
    """Statics looks for a stable equilibrium (statics._descent_step): under 30x the Euler load of
    its spans there is none, and the start says why instead of stepping from a buckled state."""
    with pytest.raises(StaticsError, match="buckled.*contact.point_spacing below"):
        Simulator(slender_rod(make_uniform_string, 1000.0))
