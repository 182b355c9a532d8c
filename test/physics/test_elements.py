"""Element invariants of the 12-DOF Timoshenko element (textbook properties, exact)."""

from __future__ import annotations

import numpy as np
import pytest

from drill_sim.physics import elements as el
from drill_sim.physics.sections import Section, cowper_shear_coefficient

PIPE = Section(0.127, 0.076, 210e9, 0.3, 7850.0)
LENGTH = 9.5


def rigid_body_modes(length: float) -> np.ndarray:
    """Six rigid motions of a two-node element: 3 translations, 3 rotations about node 1."""
    modes = np.zeros((6, 12))
    for i, dof in enumerate((0, 1, 2, 3)):  # u, v, w translation; θx rotation
        modes[i, dof] = modes[i, 6 + dof] = 1.0
    modes[4, [4, 10]] = 1.0  # rotation about y: θy = 1, w = -x
    modes[4, 8] = -length
    modes[5, [5, 11]] = 1.0  # rotation about z: θz = 1, v = +x
    modes[5, 7] = length
    return modes


def test_matrices_are_symmetric_and_gyroscopic_is_skew() -> None:
    k, m, g = el.stiffness_matrix(LENGTH, PIPE), el.mass_matrix(LENGTH, PIPE, 12.0), el.gyroscopic_matrix(LENGTH, PIPE)
    assert np.allclose(k, k.T, rtol=0, atol=1e-9 * abs(k).max())
    assert np.allclose(m, m.T, rtol=0, atol=1e-12 * abs(m).max())
    assert np.allclose(g, -g.T, rtol=0, atol=1e-12 * abs(g).max())


def test_six_rigid_body_modes_are_in_the_stiffness_null_space() -> None:
    k = el.stiffness_matrix(LENGTH, PIPE)
    forces = rigid_body_modes(LENGTH) @ k
    assert np.abs(forces).max() < 1e-9 * abs(k).max()
    assert np.linalg.matrix_rank(k, tol=1e-9 * abs(k).max()) == 6


def test_element_mass_is_rho_a_l_in_every_translation_and_torsional_inertia_rho_ip_l() -> None:
    added = 7.0
    m = el.mass_matrix(LENGTH, PIPE, added)
    modes = rigid_body_modes(LENGTH)
    assert modes[0] @ m @ modes[0] == pytest.approx(PIPE.mass_per_length * LENGTH, rel=1e-12)
    for lateral in (1, 2):
        assert modes[lateral] @ m @ modes[lateral] == pytest.approx((PIPE.mass_per_length + added) * LENGTH, rel=1e-12)
    assert modes[3] @ m @ modes[3] == pytest.approx(PIPE.polar_inertia_per_length * LENGTH, rel=1e-12)


def test_timoshenko_reduces_to_euler_bernoulli_when_shear_vanishes() -> None:
    l, ei = LENGTH, PIPE.bending_stiffness
    euler_bernoulli = ei / l**3 * np.array(
        [[12, 6 * l, -12, 6 * l], [6 * l, 4 * l**2, -6 * l, 2 * l**2], [-12, -6 * l, 12, -6 * l],
         [6 * l, 2 * l**2, -6 * l, 4 * l**2]]
    )
    assert np.allclose(el.planar_bending_stiffness(l, ei, 0.0), euler_bernoulli, rtol=1e-14)
    consistent_mass = PIPE.mass_per_length * l / 420 * np.array(
        [[156, 22 * l, 54, -13 * l], [22 * l, 4 * l**2, 13 * l, -3 * l**2], [54, 13 * l, 156, -22 * l],
         [-13 * l, -3 * l**2, -22 * l, 4 * l**2]]
    )
    assert np.allclose(el.planar_translational_mass(l, PIPE.mass_per_length, 0.0), consistent_mass, rtol=1e-13)


def test_cantilever_tip_deflection_includes_shear() -> None:
    """One element, clamped at node 1, tip load P: δ = P l³/(3EI) + P l/(κGA), exact for Timoshenko."""
    load = 1e4
    k = el.planar_bending_stiffness(LENGTH, PIPE.bending_stiffness, el.shear_parameter(LENGTH, PIPE))
    tip = np.linalg.solve(k[2:, 2:], [load, 0.0])[0]
    expected = load * LENGTH**3 / (3 * PIPE.bending_stiffness) + load * LENGTH / PIPE.shear_stiffness
    assert tip == pytest.approx(expected, rel=1e-12)


def test_cowper_coefficient_limits() -> None:
    # solid circle: 6(1+ν)/(7+6ν); thin ring: 2(1+ν)/(4+3ν) (Cowper 1966)
    assert cowper_shear_coefficient(1.0, 0.0, 0.3) == pytest.approx(6 * 1.3 / (7 + 1.8), rel=1e-12)
    assert cowper_shear_coefficient(1.0, 0.99999, 0.3) == pytest.approx(2 * 1.3 / (4 + 0.9), rel=1e-4)


def test_gyroscopic_force_of_a_tilting_spinning_section_is_ip_omega_cross_tilt_rate() -> None:
    """A rigid tilt rate θ̇y of the whole element gives the moment ρI_p l Ω θ̇y about z (sign by the
    right-hand rule: ρI_d θ̈z - ρI_p Ω θ̇y = m_z). The consistent load spreads it over the nodal
    moments and a force couple on v, so the resultant moment about node 1 is what is checked."""
    g = el.gyroscopic_matrix(LENGTH, PIPE)
    tilt = rigid_body_modes(LENGTH)[4]  # rotation about y at unit rate
    force = g @ tilt
    moment_z = force[5] + force[11] + LENGTH * force[7]
    assert moment_z == pytest.approx(-PIPE.polar_inertia_per_length * LENGTH, rel=1e-9)
