"""Sticking: wall friction and the bit hold a string below static capacity and release it above.

The stick phases are what stick-slip is made of, so sticking itself is tested, not only the
cycle. A pipe lying in a round hole and turned by a torque T first *rolls* up the wall without
slipping, until the friction it needs, w sin β, reaches μ F_n = μ w cos β: the wall holds any
torque up to R_c w sin(arctan μ_s) per node, and a sliding pipe rides at tan β = μ_k.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from drill_sim.physics.model import DOF, N_DOF
from drill_sim.stepping.simulator import Simulator

MU_S, MU_K = 0.35, 0.25


def climbed(mu: float) -> float:
    return mu / math.sqrt(1.0 + mu * mu)


@pytest.fixture
def string_on_the_wall(make_uniform_string) -> Simulator:
    cfg = make_uniform_string(
        200.0,
        well={"gravity": 9.81},
        mud={"density": 1200.0, "lateral_damping": 2e4},  # heavy mud: the rolling settles quickly
        contact={"static_friction": MU_S, "kinetic_friction": MU_K},
        bit={"initial_standoff": 0.5},  # off bottom: only the wall resists
        top_drive={"mode": "torque"},
    )
    return Simulator(cfg)


def weight_moment(sim: Simulator) -> float:
    """Σ R_c w_i over the nodes resting on the wall [N·m]."""
    return float(np.sum(sim.equilibrium.normal_force * sim.model.contact_radius))


def spin(sim: Simulator) -> np.ndarray:
    return sim.state.v[DOF["theta_x"] :: N_DOF]


def test_wall_holds_the_string_below_static_friction(string_on_the_wall: Simulator) -> None:
    sim = string_on_the_wall
    torque = 0.5 * climbed(MU_S) * weight_moment(sim)
    sim.set_torque_command(torque)
    sim.advance(8.0)
    assert np.abs(spin(sim)).max() < 2e-3  # rad/s: settled on the wall (the rolling pendulum decays)
    assert sim.state.wall_stuck[1:-1].all()
    friction_torque = -np.sum(sim.model.contact_radius * sim.state.wall_force[:, 0])
    assert friction_torque == pytest.approx(torque, rel=0.02)


def test_sliding_contacts_carry_kinetic_friction_and_restick_below_it(string_on_the_wall: Simulator) -> None:
    sim = string_on_the_wall
    moment = weight_moment(sim)
    sim.set_torque_command(1.5 * climbed(MU_S) * moment)
    sim.advance(2.0)
    assert spin(sim).min() > 0.5 and not sim.state.wall_stuck.any()
    s = sim.state
    touching = s.normal > 0
    assert np.hypot(*s.wall_force[touching].T) == pytest.approx(MU_K * s.normal[touching], rel=1e-9)
    # between kinetic and static: once sliding it keeps sliding (static friction is not regained)
    sim.set_torque_command(0.5 * (climbed(MU_K) + climbed(MU_S)) * moment)
    sim.advance(3.0)
    assert spin(sim).min() > 0.5
    # below kinetic: it decelerates and sticks again
    sim.set_torque_command(0.5 * climbed(MU_K) * moment)
    sim.advance(8.0)
    assert np.abs(spin(sim)).max() < 2e-2
    assert sim.state.wall_stuck[1:-1].all()


def test_stuck_bit_holds_its_torque(make_uniform_string) -> None:
    """The bit's stick spring regularises the set-valued stick regime; its only error is the
    elastic angle T/k_b (bounded here), and a held bit does not turn."""
    cfg = make_uniform_string(
        100.0,
        well={"gravity": 9.81, "vertical_length": 200.0},
        contact={"static_friction": 0.0, "kinetic_friction": 0.0},
        top_drive={"initial_hook_load": 25e3, "mode": "torque"},
        bit={"law": "velocity_weakening", "velocity_weakening": {"drillability": 0.0}},
        damping={"stiffness_coefficient": 2e-3},
    )
    sim = Simulator(cfg)
    vw = cfg.bit.velocity_weakening
    capacity = 0.5 * cfg.bit.rgd.geometry_number * cfg.bit.radius * sim.equilibrium.wob * vw.static_friction
    torque = 0.8 * capacity
    bit = sim.model.dof(sim.model.bit_node, "theta_x")
    angles, held = [], []
    for k in range(60):  # ramp over 3 s (slow against the 1 s torsional period), then hold 3 s
        sim.set_torque_command(torque * min(1.0, (k + 1) / 30))
        sim.advance(0.1)
        angles.append(sim.state.q[bit])
        held.append(sim.outputs().tob)
        assert sim.state.bit[3] == 2  # BitRegime.STICK throughout
    assert np.abs(angles).max() <= 1.2 * torque / cfg.bit.stick_stiffness
    # the top drive rocks on the string's torsional spring (lightly damped); on average the bit holds T
    assert np.mean(held[30:]) == pytest.approx(torque, rel=0.03)
