"""Two-node, 12-DOF Timoshenko beam element for a spinning drillstring.

Degrees of freedom, in this order at each node and for the whole module:

    index  0  1  2  3   4   5
    dof    u  v  w  θx  θy  θz

u is axial (x, along the hole from the top to the bit), v is lateral vertical (y, up), w is
lateral horizontal (z), θx is torsion and θy, θz are the bending rotations about y and z.
An element's vector is ``[node 1 dofs, node 2 dofs]``.

Bending in the x-y plane uses (v, θz) with θz = +dv/dx; in the x-z plane (w, θy) with
θy = -dw/dx (right-handed rotations). Both planes share the planar Timoshenko matrices of
Przemieniecki (*Theory of Matrix Structural Analysis*, 1968, §5 and §11), which are exact for
a static Timoshenko beam and reduce to Euler-Bernoulli as the shear parameter Φ → 0. The x-z
plane sees them through ``_FLIP`` = diag(1, -1, 1, -1), the sign change of its rotation.

Each function is pure: (length, section, material) in, a fresh 12x12 array out, so tests
check every block against the textbook (symmetry, rigid-body null space, element mass).
"""

from __future__ import annotations

import numpy as np

from drill_sim.physics import dofs
from drill_sim.physics.sections import Section

DOFS_PER_NODE = dofs.N_DOF
DOF_INDEX = dofs.INDEX

# Element DOF positions of each planar problem, in the planar order (disp1, rot1, disp2, rot2).
AXIAL = np.array([0, 6])
TORSION = np.array([3, 9])
BEND_XY = np.array([1, 5, 7, 11])  # v1, θz1, v2, θz2
BEND_XZ = np.array([2, 4, 8, 10])  # w1, θy1, w2, θy2
_FLIP = np.diag([1.0, -1.0, 1.0, -1.0])


def shear_parameter(length: float, section: Section) -> float:
    """Φ = 12 EI / (κ G A l²): the ratio of shear to bending flexibility of the element."""
    return 12.0 * section.bending_stiffness / (section.shear_stiffness * length**2)


def planar_bending_stiffness(length: float, ei: float, phi: float) -> np.ndarray:
    """4x4 Timoshenko bending stiffness in (disp1, rot1, disp2, rot2), rot = +d(disp)/dx."""
    l = length
    return ei / ((1.0 + phi) * l**3) * np.array(
        [
            [12.0, 6.0 * l, -12.0, 6.0 * l],
            [6.0 * l, (4.0 + phi) * l**2, -6.0 * l, (2.0 - phi) * l**2],
            [-12.0, -6.0 * l, 12.0, -6.0 * l],
            [6.0 * l, (2.0 - phi) * l**2, -6.0 * l, (4.0 + phi) * l**2],
        ]
    )


def planar_translational_mass(length: float, mass_per_length: float, phi: float) -> np.ndarray:
    """4x4 consistent translational mass of the Timoshenko element (Przemieniecki eq 11.41)."""
    l, p = length, phi
    m11 = 13 / 35 + 7 * p / 10 + p**2 / 3
    m12 = (11 / 210 + 11 * p / 120 + p**2 / 24) * l
    m13 = 9 / 70 + 3 * p / 10 + p**2 / 6
    m14 = -(13 / 420 + 3 * p / 40 + p**2 / 24) * l
    m22 = (1 / 105 + p / 60 + p**2 / 120) * l**2
    m24 = -(1 / 140 + p / 60 + p**2 / 120) * l**2
    matrix = np.array(
        [
            [m11, m12, m13, m14],
            [m12, m22, -m14, m24],
            [m13, -m14, m11, -m12],
            [m14, m24, -m12, m22],
        ]
    )
    return mass_per_length * l / (1.0 + p) ** 2 * matrix


def planar_rotary_inertia(length: float, inertia_per_length: float, phi: float) -> np.ndarray:
    """4x4 rotary-inertia mass ∫ρI ψᵀψ dx of the Timoshenko element (Przemieniecki eq 11.42).

    ``inertia_per_length`` is ρI (kg·m). Also the kernel of the gyroscopic matrix.
    """
    l, p = length, phi
    r12 = (1 / 10 - p / 2) * l
    r22 = (2 / 15 + p / 6 + p**2 / 3) * l**2
    r24 = (-1 / 30 - p / 6 + p**2 / 6) * l**2
    matrix = np.array(
        [
            [6 / 5, r12, -6 / 5, r12],
            [r12, r22, -r12, r24],
            [-6 / 5, -r12, 6 / 5, -r12],
            [r12, r24, -r12, r22],
        ]
    )
    return inertia_per_length / ((1.0 + p) ** 2 * l) * matrix


def planar_geometric_stiffness(length: float) -> np.ndarray:
    """4x4 ∫ N'ᵀ N' dx of the cubic bending field: the geometric stiffness per newton of tension.

    The Euler-Bernoulli field is used for it (Przemieniecki eq 15.2); for the slender drillstring
    elements Φ < 0.05, and the shear correction to the stress stiffness is below 0.1%.
    """
    l = length
    return (1.0 / (30.0 * l)) * np.array(
        [
            [36.0, 3.0 * l, -36.0, 3.0 * l],
            [3.0 * l, 4.0 * l**2, -3.0 * l, -(l**2)],
            [-36.0, -3.0 * l, 36.0, -3.0 * l],
            [3.0 * l, -(l**2), -3.0 * l, 4.0 * l**2],
        ]
    )


def _place(target: np.ndarray, rows: np.ndarray, cols: np.ndarray, block: np.ndarray) -> None:
    target[rows[:, None], cols] += block  # np.ix_ without its dtype checks: a model build places 10 blocks per element


def stiffness_matrix(length: float, section: Section) -> np.ndarray:
    """Linear elastic stiffness: axial EA/l, torsion GJ/l, Timoshenko bending in both planes."""
    k = np.zeros((12, 12))
    bar = np.array([[1.0, -1.0], [-1.0, 1.0]]) / length
    _place(k, AXIAL, AXIAL, section.axial_stiffness * bar)
    _place(k, TORSION, TORSION, section.torsional_stiffness * bar)
    bend = planar_bending_stiffness(length, section.bending_stiffness, shear_parameter(length, section))
    _place(k, BEND_XY, BEND_XY, bend)
    _place(k, BEND_XZ, BEND_XZ, _FLIP @ bend @ _FLIP)
    return k


def mass_matrix(length: float, section: Section, lateral_added_mass: float = 0.0) -> np.ndarray:
    """Consistent mass: ρA axial and lateral, ρI rotary inertia, ρI_p torsion.

    ``lateral_added_mass`` (kg/m) is the mud moving with the pipe laterally (inner column plus
    the annulus' confined added mass); it loads the lateral translations only.
    """
    m = np.zeros((12, 12))
    phi = shear_parameter(length, section)
    rod = np.array([[2.0, 1.0], [1.0, 2.0]]) * length / 6.0
    _place(m, AXIAL, AXIAL, section.mass_per_length * rod)
    _place(m, TORSION, TORSION, section.polar_inertia_per_length * rod)
    lateral = planar_translational_mass(length, section.mass_per_length + lateral_added_mass, phi)
    lateral += planar_rotary_inertia(length, section.rotary_inertia_per_length, phi)
    _place(m, BEND_XY, BEND_XY, lateral)
    _place(m, BEND_XZ, BEND_XZ, _FLIP @ lateral @ _FLIP)
    return m


def geometric_stiffness_unit(length: float) -> np.ndarray:
    """12x12 geometric stiffness for one newton of tension: K_g(P) = P · this."""
    k = np.zeros((12, 12))
    g = planar_geometric_stiffness(length)
    _place(k, BEND_XY, BEND_XY, g)
    _place(k, BEND_XZ, BEND_XZ, _FLIP @ g @ _FLIP)
    return k


def gyroscopic_matrix(length: float, section: Section) -> np.ndarray:
    """Skew gyroscopic matrix G per rad/s of spin: the force is -Ω G q̇.

    The spinning cross-section's angular momentum gives, for small rotations,
    ρI_d θ̈y + ρI_p Ω θ̇z = m_y and ρI_d θ̈z - ρI_p Ω θ̇y = m_z, so G couples
    θy-rows to θz-columns with +ρI_p ∫ψᵀψ and the reverse with its negative transpose. The
    paper's eqs 5b-7 carry these as products θy·θ̇z etc.; docs/model.md (§6, D3) reads them so.
    """
    phi = shear_parameter(length, section)
    # Rotation fields: θz = ψ·(v1, θz1, v2, θz2), θy = ψ·FLIP'·(w1, θy1, w2, θy2) with FLIP' = -FLIP.
    r = planar_rotary_inertia(length, section.polar_inertia_per_length, phi)
    coupling = -_FLIP @ r  # rows: x-z dofs (θy field), cols: x-y dofs (θz field)
    g = np.zeros((12, 12))
    _place(g, BEND_XZ, BEND_XY, coupling)
    _place(g, BEND_XY, BEND_XZ, -coupling.T)
    return g
