"""Natural frequencies against closed forms (tolerance 0.5 %, as the issue asks; typically 1e-4)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from drill_sim import config
from drill_sim.physics.modal import End, ModalBoundary, modal_analysis
from drill_sim.physics.sections import Section

TOLERANCE = 0.005
CLAMPED_FREE = ModalBoundary(top_axial=End.CLAMPED, top_torsion=End.CLAMPED, bit_axial=End.FREE,
                             bit_torsion=End.FREE, wall_contact=False)
STEEL = dict(youngs_modulus=210e9, poisson_ratio=0.3, density=7850.0)


def frequencies(modes, kind: str, count: int) -> np.ndarray:
    return np.array([m.frequency for m in modes if m.kind == kind][:count])


def test_uniform_clamped_free_rod_matches_quarter_wave(make_uniform_string) -> None:
    length = 1000.0
    modes = modal_analysis(make_uniform_string(length), count=4, boundary=CLAMPED_FREE, kinds=("axial", "torsional"))
    pipe = Section(0.127, 0.076, **STEEL)
    n = np.arange(1, 5)
    torsional = (2 * n - 1) * pipe.torsional_wave_speed / (4 * length)
    axial = (2 * n - 1) * pipe.axial_wave_speed / (4 * length)
    assert frequencies(modes, "torsional", 4) == pytest.approx(torsional, rel=TOLERANCE)
    assert frequencies(modes, "axial", 4) == pytest.approx(axial, rel=TOLERANCE)
    assert all(m.energy_fractions[m.kind] > 0.999 for m in modes)


def test_torsion_with_lumped_bit_inertia_matches_transcendental_equation(make_uniform_string) -> None:
    """(ωL/c) tan(ωL/c) = ρI_pL / J_b for a clamped rod carrying an inertia J_b at its free end."""
    length, bit_inertia = 3000.0, 200.0
    cfg = make_uniform_string(length, bit={"inertia": bit_inertia})
    pipe = Section(0.127, 0.076, **STEEL)
    ratio = pipe.polar_inertia_per_length * length / bit_inertia
    roots = [brentq(lambda x: x * math.tan(x) - ratio, (k - 1) * math.pi + 1e-9, (k - 0.5) * math.pi - 1e-9)
             for k in (1, 2, 3)]
    expected = np.array(roots) * pipe.torsional_wave_speed / length / (2 * math.pi)
    modes = modal_analysis(cfg, count=3, boundary=CLAMPED_FREE, kinds=("torsional",))
    assert frequencies(modes, "torsional", 3) == pytest.approx(expected, rel=TOLERANCE)


def timoshenko_pinned_pinned(section: Section, length: float, n: int) -> float:
    """Lowest root of (κGAk² - mω²)(ρIω² - EIk² - κGA) + (κGAk)² = 0, k = nπ/L [Hz]."""
    k = n * math.pi / length
    kga, ei = section.shear_stiffness, section.bending_stiffness
    m, rho_i = section.mass_per_length, section.rotary_inertia_per_length
    # a ω⁴ + b ω² + c = 0
    a = -m * rho_i
    b = kga * k**2 * rho_i + m * (ei * k**2 + kga)
    c = kga * k**2 * (-ei * k**2 - kga) + (kga * k) ** 2
    omega2 = (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)
    return math.sqrt(omega2) / (2 * math.pi)


def test_pinned_pinned_span_matches_timoshenko_theory(make_uniform_string) -> None:
    """A stubby collar span, where shear and rotary inertia matter (Euler-Bernoulli is 2.3 % off at n = 3)."""
    length, od, id_ = 4.0, 0.1651, 0.0714
    cfg = make_uniform_string(length, od, id_, element=0.1, well={"hole_diameter": 0.3})
    section = Section(od, id_, **STEEL)
    expected = np.array([timoshenko_pinned_pinned(section, length, n) for n in (1, 2, 3)])
    euler = np.array([(n * math.pi / length) ** 2 * math.sqrt(section.bending_stiffness / section.mass_per_length)
                      / (2 * math.pi) for n in (1, 2, 3)])
    modes = modal_analysis(cfg, count=6, boundary=ModalBoundary(wall_contact=False), kinds=("lateral",))
    lateral = frequencies(modes, "lateral", 6)[::2]  # each bending frequency appears in both planes
    assert lateral == pytest.approx(expected, rel=TOLERANCE)
    assert abs(euler[2] / expected[2] - 1) > 2 * TOLERANCE, "the case must tell Timoshenko from Euler-Bernoulli"


def torsional_transfer_frequencies(cfg: config.Config, count: int) -> np.ndarray:
    """Exact torsional frequencies [Hz] of a stack of uniform sections (wave solution per section).

    Top: the drive inertia J_td on the speed loop's spring K_i; bottom: the bit inertia J_b. In a
    section θ = A cos kx + B sin kx, k = ω/c, and the torque T = GI_p θ' carries (θ, T) across it
    by the transfer matrix [[cos kL, sin kL/(GI_p k)], [−GI_p k sin kL, cos kL]]. The top node's
    balance gives T(0) = (K_i − ω²J_td) θ(0), the bit's T(L) = ω²J_b θ(L).
    """
    mat = cfg.material
    sections = [(s.length, Section(s.outer_diameter, s.inner_diameter, mat.youngs_modulus, mat.poisson_ratio,
                                   mat.density)) for s in cfg.sections]

    def residual(f: float) -> float:
        w = 2 * math.pi * f
        theta, torque = 1.0, cfg.top_drive.speed_ki - w**2 * cfg.top_drive.inertia
        for length, sec in sections:
            k, gip = w / sec.torsional_wave_speed, sec.torsional_stiffness
            theta, torque = (theta * math.cos(k * length) + torque * math.sin(k * length) / (gip * k),
                             -theta * gip * k * math.sin(k * length) + torque * math.cos(k * length))
        return torque - w**2 * cfg.bit.inertia * theta

    grid = np.linspace(1e-3, 5.0, 20001)
    values = np.array([residual(f) for f in grid])
    roots = [brentq(residual, a, b) for a, b, fa, fb in zip(grid, grid[1:], values, values[1:]) if fa * fb < 0]
    return np.array(roots[:count])


def test_default_rig_torsional_modes_match_the_wave_solution_of_its_sections() -> None:
    """The default rig: three sections, the drive's K_i and J_td on top, the bit inertia below.

    Kinds are labelled by energy; the first three torsional frequencies agree with the exact
    solution within the stated 0.5 % (observed 1e-6 to 3e-5: 10 m elements resolve a 3 km quarter wave).
    """
    cfg = config.Config()
    modes = modal_analysis(cfg, count=3)
    assert {m.kind for m in modes} == {"axial", "torsional", "lateral"}
    assert all(m.energy_fractions[m.kind] > 0.99 for m in modes)
    assert frequencies(modes, "torsional", 3) == pytest.approx(torsional_transfer_frequencies(cfg, 3), rel=TOLERANCE)
