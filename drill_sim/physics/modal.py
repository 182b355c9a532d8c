"""Natural frequencies of the string linearised about its static equilibrium.

Drilling engineers pick rotary speeds away from the string's resonances: a lateral mode is
excited at 1x rotation (mass imbalance, bent pipe) and, like the axial and torsional modes, at
the bit's blade-pass frequency n_b x rotation. :func:`modal_analysis` returns each mode with
its frequency, its kind (by where its kinetic energy lies) and those two rotary speeds.

Linearisation: K + Σ P_e K̂_g,e with the static effective tension P_e; the wall contact of
nodes resting on the wall as a normal spring k_im·L_i along the contact normal (sliding
contact: no tangential stick springs, as in a rotating string). Boundary conditions follow the
config unless :class:`ModalBoundary` says otherwise: the top drive's speed loop acts on the
top node as the torsional spring K_i (its K_p is damping, dropped in an undamped analysis)
with the drive inertia J_td; the top is axially free with the vertical string's mass lumped
there (force-controlled hook); on bottom the bit rests axially on the rock's cutting stiffness
n_b ζ ε a (RGD) or k_r (velocity weakening), torsionally free with its inertia.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np
import scipy.linalg
import scipy.sparse.linalg

from drill_sim.config import BitLaw, Config
from drill_sim.physics.model import DOF, N_DOF, DrillstringModel, build_model
from drill_sim.physics import _kernels as kernels
from drill_sim.physics import bundles
from drill_sim.units import RPM_PER_HZ
from drill_sim.physics.statics import start_equilibrium
from drill_sim.linalg import banded


class End(str, Enum):
    FREE = "free"
    CLAMPED = "clamped"
    CONFIG = "config"  # what the config's top drive / bit imply (see module docstring)


@dataclass(frozen=True)
class ModalBoundary:
    top_axial: End = End.CONFIG
    top_torsion: End = End.CONFIG
    bit_axial: End = End.CONFIG
    bit_torsion: End = End.CONFIG
    wall_contact: bool = True


KINDS = ("axial", "torsional", "lateral")
_KIND_DOFS = {"axial": (DOF["u"],), "torsional": (DOF["theta_x"],),
              "lateral": (DOF["v"], DOF["w"], DOF["theta_y"], DOF["theta_z"])}


@dataclass(frozen=True)
class Mode:
    frequency: float  # [Hz]
    kind: str  # 'axial' | 'torsional' | 'lateral': where most kinetic energy is
    energy_fractions: dict[str, float]
    critical_rpm: float  # rotary speed exciting the mode at 1x [rev/min]
    blade_pass_rpm: float  # rotary speed whose blade pass n_b x excites it [rev/min]
    shape: np.ndarray  # mass-normalised mode shape over all DOFs


def linearised_matrices(model: DrillstringModel, boundary: ModalBoundary = ModalBoundary()):
    """(K, M, fixed) of the linearised string, K and M in band storage."""
    config = model.config
    params = bundles.parameters(config, model)
    on_bottom = config.bit.initial_standoff == 0.0
    eq = start_equilibrium(model, params)
    stiffness = model.stiffness + model.geometric_stiffness(eq.axial_force)
    if boundary.wall_contact:
        for node in map(int, np.flatnonzero(eq.normal_force[: model.n_nodes] > 0)):
            y, z = eq.q[model.dof(node, "v")], eq.q[model.dof(node, "w")]
            r = np.hypot(y, z)
            ny, nz = y / r, z / r
            # ∂(F_n n)/∂x = k n nᵀ + (F_n / r)(I - n nᵀ): the normal spring, and the restoring
            # stiffness of a pipe displaced along the round wall (the "gravity pendulum" of a
            # string lying on the low side)
            k, hoop = model.node_wall_stiffness[node], eq.normal_force[node] / r
            iv = model.dof(node, "v")
            stiffness[0, iv] += k * ny * ny + hoop * nz * nz
            stiffness[1, iv] += (k - hoop) * ny * nz
            stiffness[0, iv + 1] += k * nz * nz + hoop * ny * ny
        if model.contact_element.size:  # the points inside long elements, as the time stepper has them
            state = bundles.new_step_state(model)._replace(normal=eq.normal_force)
            kernels.contact_point_tangent(eq.q, 1.0, 0.0, 0.0, bundles.string_arrays(model), state,
                                          np.arange(model.n_dof), stiffness)
    fixed = model.fixed.copy()
    top_u, top_t = model.dof(0, "u"), model.dof(0, "theta_x")
    bit_u, bit_t = model.dof(model.bit_node, "u"), model.dof(model.bit_node, "theta_x")
    if boundary.top_torsion is End.CONFIG:
        stiffness[0, top_t] += config.top_drive.speed_ki
    fixed[top_t] |= boundary.top_torsion is End.CLAMPED
    fixed[top_u] |= boundary.top_axial is End.CLAMPED
    if boundary.bit_axial is End.CONFIG and on_bottom:
        if config.bit.law is BitLaw.RGD:
            r = config.bit.rgd
            stiffness[0, bit_u] += config.bit.blades * r.cutting_orientation * r.intrinsic_specific_energy * config.bit.radius
        else:
            stiffness[0, bit_u] += config.bit.velocity_weakening.rock_stiffness
    fixed[bit_u] |= boundary.bit_axial is End.CLAMPED
    fixed[bit_t] |= boundary.bit_torsion is End.CLAMPED
    return stiffness, model.mass, fixed


def modal_analysis(
    config_or_model: Config | DrillstringModel,
    count: int = 10,
    boundary: ModalBoundary = ModalBoundary(),
    kinds: tuple[str, ...] = KINDS,
) -> list[Mode]:
    """The ``count`` lowest modes of each kind, sorted by frequency.

    Axial, torsional and lateral motion decouple in the linearised (non-spinning) string, so
    each kind is its own eigenproblem: a long string's hundreds of low lateral modes do not
    crowd the torsional ones out of the list. The energy fractions confirm the label.
    """
    model = config_or_model if isinstance(config_or_model, DrillstringModel) else build_model(config_or_model)
    stiffness, mass, fixed = linearised_matrices(model, boundary)
    k_all, m_all = banded.to_sparse(stiffness), banded.to_sparse(mass)
    blades = model.config.bit.blades
    modes = []
    for kind in kinds:
        in_kind = np.zeros(model.n_dof, dtype=bool)
        for d in _KIND_DOFS[kind]:
            in_kind[d::N_DOF] = True
        free = np.flatnonzero(in_kind & ~fixed)
        k = k_all[free][:, free].tocsc()
        m = m_all[free][:, free].tocsc()
        wanted = min(count, free.size - 1)
        if wanted < 1:
            continue
        # shift below zero so a rigid-body mode (e.g. a free top drive) does not make K - σM singular
        shift = -1e-6 * abs(k.diagonal()).max() / abs(m.diagonal()).max()
        if free.size <= 200:
            values, vectors = scipy.linalg.eigh(k.toarray(), m.toarray())
            values, vectors = values[:wanted], vectors[:, :wanted]
        else:
            values, vectors = scipy.sparse.linalg.eigsh(k, k=wanted, M=m, sigma=shift, which="LM")
        for index in np.argsort(values):
            shape = np.zeros(model.n_dof)
            shape[free] = vectors[:, index]
            kinetic = shape * (m_all @ shape)
            total = kinetic.sum()
            fractions = {name: float(sum(kinetic[d::N_DOF].sum() for d in dofs) / total)
                         for name, dofs in _KIND_DOFS.items()}
            frequency = float(np.sqrt(max(values[index], 0.0)) / (2.0 * np.pi))
            rpm = RPM_PER_HZ * frequency
            modes.append(Mode(frequency, kind, fractions, rpm, rpm / blades, shape))
    return sorted(modes, key=lambda mode: mode.frequency)
