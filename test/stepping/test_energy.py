"""Energy conservation of the undamped, frictionless string (Newmark average acceleration).

With damping, friction, contact and bit forces off, the model is conservative: kinetic energy
½vᵀMv plus the von Kármán strain energy Σ ½EA l ε² + bending/torsion/shear energy, with the
gyroscopic forces doing no work. The average-acceleration scheme conserves the energy of a
linear system exactly; the geometric nonlinearity costs O(Δt²). Stated bound: relative drift
below 2e-4 over 4000 steps (observed 1e-5).
"""

from __future__ import annotations

import numpy as np

from drill_sim.physics import elements
from drill_sim.physics.model import DOF, N_DOF
from drill_sim.linalg import banded
from drill_sim.stepping.simulator import Simulator

DRIFT_BOUND = 2e-4


def total_energy(sim: Simulator) -> float:
    m, q, v = sim.model, sim.state.q, sim.state.v
    kinetic = 0.5 * v @ (banded.to_sparse(m.mass) @ v)
    strain = 0.5 * q @ (banded.to_sparse(m.stiffness) @ q)
    for e, length in enumerate(m.element_length):
        qe = q[N_DOF * e : N_DOF * e + 12]
        linear = (qe[6] - qe[0]) / length
        strain_vk = linear + 0.5 * qe @ elements.geometric_stiffness_unit(length) @ qe / length
        strain += 0.5 * m.element_axial_stiffness[e] * length * (strain_vk**2 - linear**2)
    return float(kinetic + strain)


def test_undamped_frictionless_string_conserves_energy(make_uniform_string) -> None:
    cfg = make_uniform_string(
        300.0,
        well={"hole_diameter": 0.5},  # no wall contact
        contact={"static_friction": 0.0, "kinetic_friction": 0.0, "wall_damping": 0.0},
        damping={"mass_coefficient": 0.0, "stiffness_coefficient": 0.0},
        mud={"lateral_damping": 0.0},
        bit={"initial_standoff": 1.0},  # off bottom: no bit forces
        top_drive={"mode": "torque"},  # zero motor torque: a free top end
        solver={"integrator": "newmark", "time_step": 0.002, "tolerance": 1e-10},
    )
    sim = Simulator(cfg)
    x = sim.model.node_x / sim.model.length
    v = np.zeros(sim.model.n_dof)
    v[DOF["theta_x"] :: N_DOF] = 8.0 + 2.0 * np.sin(np.pi * x)  # spin, so gyroscopic coupling acts
    v[DOF["v"] :: N_DOF] = 0.03 * np.sin(np.pi * x)
    v[DOF["w"] :: N_DOF] = 0.02 * np.sin(2 * np.pi * x)
    v[DOF["u"] :: N_DOF] = 0.05 * np.cos(np.pi * x)
    sim.impose(v=v)
    start = total_energy(sim)
    energies = []
    for _ in range(40):
        sim.advance(0.2)
        energies.append(total_energy(sim))
        assert sim.state.normal.max() == 0.0  # never touched the wall: no penalty energy to count
    drift = np.max(np.abs(np.array(energies) / start - 1.0))
    assert drift < DRIFT_BOUND, drift
    assert np.abs(sim.state.q[DOF["v"] :: N_DOF]).max() > 0.02  # it did move laterally
