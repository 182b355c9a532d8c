"""Static equilibrium against beam theory and force balance."""

from __future__ import annotations

import numpy as np
import pytest

from drill_sim import config
from drill_sim.physics.model import DOF, N_DOF, build_model
from drill_sim.physics.sections import Section
from drill_sim.physics.statics import solve_static
from drill_sim.physics.bundles import parameters


def equilibrium(cfg: config.Config):
    model = build_model(cfg)
    eq = solve_static(model, parameters(cfg, model), cfg.top_drive.initial_hook_load,
                      on_bottom=cfg.bit.initial_standoff == 0.0)
    return model, eq


def test_sag_of_a_pinned_span_under_buoyed_weight_matches_timoshenko_beam_theory(make_uniform_string) -> None:
    """Midspan deflection 5wL⁴/(384EI) + wL²/(8κGA), w = g(ρ_sA_s + ρ_fA_i - ρ_fA_o).

    Cubic Timoshenko elements with consistent loads are nodally exact, so the tolerance is 1e-6.
    The span is short enough not to touch the wall (sag 3 cm < clearance 4.4 cm).
    """
    length, mud = 10.0, 1200.0
    cfg = make_uniform_string(length, element=1.0, well={"gravity": 9.81}, mud={"density": mud})
    model, eq = equilibrium(cfg)
    pipe = Section(0.127, 0.076, 210e9, 0.3, 7850.0)
    weight = 9.81 * (pipe.mass_per_length + mud * pipe.inner_area - mud * pipe.outer_area)
    expected = 5 * weight * length**4 / (384 * pipe.bending_stiffness) + weight * length**2 / (8 * pipe.shear_stiffness)
    middle = int(np.argmin(np.abs(model.node_x - length / 2)))
    assert -eq.q[model.dof(middle, "v")] == pytest.approx(expected, rel=1e-6)
    assert eq.normal_force.max() == 0.0


def test_long_string_rests_on_the_low_side_and_the_hook_side_force_reaches_the_bit() -> None:
    """Without friction at rest, each interior node's wall force is its buoyed weight, and the
    WOB is W_v - HL₀ plus the bore-flow drag along the string."""
    cfg = config.Config()
    model, eq = equilibrium(cfg)
    interior = slice(6, 268)  # the drill pipe, away from its ends and the heavier pipe below
    assert eq.normal_force[interior] == pytest.approx(model.node_buoyed_weight[interior], rel=2e-3)
    v = eq.q[DOF["v"] :: N_DOF][interior]
    assert np.all(v < -model.node_clearance[interior])  # pressed into the low side
    flow_drag = model.constant_force[DOF["u"] :: N_DOF].sum()
    expected_wob = model.vertical_weight - cfg.top_drive.initial_hook_load + flow_drag
    assert eq.wob == pytest.approx(expected_wob, rel=1e-6)


def test_off_bottom_start_hangs_the_string_on_the_hook() -> None:
    cfg = config.load(None, ["bit.initial_standoff=0.5"])
    model, eq = equilibrium(cfg)
    flow_drag = model.constant_force[DOF["u"] :: N_DOF].sum()
    assert eq.wob == 0.0
    assert eq.hook_load == pytest.approx(model.vertical_weight + flow_drag, rel=1e-9)
