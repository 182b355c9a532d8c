"""The discretised drillstring: mesh, assembled band matrices and per-node contact data.

:func:`build_model` turns a :class:`~drill_sim.config.Config` into a frozen
:class:`DrillstringModel` of plain numpy arrays. Nothing here changes during a run; the time
stepper reads these arrays and owns the state.

Modelling choices made here, where the paper is silent or garbled (docs/model.md §22 lists them all):

* **Mesh.** Nodes at every section boundary and every stabiliser; between them, equal
  elements no longer than ``mesh.max_element_length``.
* **Boundary conditions.** Top (x = 0, heel of the horizontal section): the lateral motion is
  held on the hole axis (v = w = 0) with free bending rotations, the top drive's inertia J_td
  sits on θx, and the vertical part of the well is lumped as a mass m_v = ρ_s A_s L_v on u
  and a buoyed weight W_v pushing the string. Bit (x = L): lateral motion held on the hole
  axis ("bit held near the hole axis"), bit mass and polar inertia lumped on u and θx.
* **Fluid (eqs 17-25).** Lateral added mass ρ_f A_i + C_m ρ_f A_o with the confinement
  coefficient C_m = ((D_h/D_o)²+1)/((D_h/D_o)²-1) (Chen, Wambsganss & Jendrzejczyk 1976; the
  paper's D_f applied to the displaced area, the usual form). Lateral damping per metre
  ½C_f ρ_f D_o U_e + c_f (eq 23, second term); the rotational term of eq 23 with coefficient
  2ρ_f Q (C_m - 1), which is what 2(D_f ρ_f A_e U_e - M_f U_i) is when A_e U_e = A_i U_i = Q.
  The hydrostatic pressure terms of eq 24 reduce, for a string in a mud-filled hole, to
  buoyancy plus the effective-tension convention (Lubinski; Sparks 1984): the axial force in
  this model *is* the effective tension, so only the flow terms -ρ_f A_i U_i² - C_m ρ_f A_a U_e²
  remain as a constant compressive geometric stiffness. The axial force of eq 25 is read as the
  Fanning wall shear of the bore flow (toward the bit) and of the annular flow (toward the top):
  ½ C_f ρ_f π (D_i U_i² - D_o U_e²) per metre. The frictional pressure-gradient term of eq 24
  is neglected (below 10⁻⁴ of the bending stiffness for these flows).
* **Gravity (eqs 3-4).** The buoyed weight per metre g(ρ_s A_s + ρ_f A_i - ρ_f A_o), as a
  consistent load on v; the well is horizontal, so gravity has no axial part.
* **Damping (eq 28).** C = Θ₁M + Θ₂K on the distributed string (lumped top-drive, vertical-string
  and bit masses excluded, so a rigidly spinning string sees no Rayleigh drag from them), plus
  the fluid damping above.
* **Contact (eq 9).** Lumped at contact points with their tributary length, per-metre penalty
  stiffness, clearance (D_h - D_c)/2 where D_c is the stabiliser diameter or the larger adjacent
  pipe OD. The contact points are the nodes and, in an element longer than
  ``contact.point_spacing``, equally spaced points inside it (``contact_element``,
  ``contact_xi``), where the pipe's position is the element's own interpolation (Hermite cubic
  in bending, linear in u and θx; the shear correction of the Timoshenko shape functions,
  Φ = 12EI/(κGAl²) < 10⁻³ here, is left out). The paper lumps contact at nodes of elements short
  enough that this does not matter; on a coarse mesh, contact at nodes alone lets a long
  element bow through the wall between them under the WOB (its Euler load π²EI/l² falls below
  the WOB: 26 kN for 30 m of 5" pipe), which the wall in fact prevents all along the pipe
  (the sinusoidal-buckling load of Dawson & Paslay 1984 is ~220 kN there). Interior points
  restore that support, so the mesh can be chosen for the dynamics it must resolve.
  The stick springs of wall and bit friction are regularisations, not physics; each carries the
  damping that makes it critical for the node's torsional inertia, so a contact captured with
  some speed left settles instead of ringing (and breaking loose early).
"""

from __future__ import annotations

import functools

import math
from dataclasses import dataclass

import numpy as np

from drill_sim.config import Config
from drill_sim.physics import elements
from drill_sim.physics.sections import Section
from drill_sim.linalg import banded

DOF = elements.DOF_INDEX
N_DOF = elements.DOFS_PER_NODE


@dataclass(frozen=True)
class DrillstringModel:
    """Immutable arrays of the discretised string. Lengths in m, masses in kg, forces in N."""

    config: Config
    node_x: np.ndarray  # node positions from the top [m]
    element_section: np.ndarray  # index into config.sections per element
    sections: tuple[Section, ...]
    element_length: np.ndarray  # [m]
    element_axial_stiffness: np.ndarray  # EA [N]
    element_flow_force: np.ndarray  # constant effective-tension change from the flow [N]
    element_spin_inertia: np.ndarray  # (n_el, 4, 4) ρI_p ∫ψᵀψ dx: the gyroscopic block (elements.gyroscopic_matrix)
    mass: np.ndarray  # M in band storage
    stiffness: np.ndarray  # K in band storage
    damping: np.ndarray  # C in band storage
    constant_force: np.ndarray  # gravity and flow drag [N, N·m]
    node_tributary: np.ndarray  # [m]
    node_pipe_radius: np.ndarray  # outer radius of the pipe around the node, tributary-weighted [m] (mud Couette flow)
    node_buoyed_weight: np.ndarray  # w_b·tributary length [N]
    # Wall contact points: the n_nodes nodes first, then the points inside long elements.
    contact_element: np.ndarray  # element of each interior point (int64)
    contact_xi: np.ndarray  # its position in the element, 0 < ξ < 1 from the element's first node
    contact_clearance: np.ndarray  # radial clearance δ [m]
    contact_radius: np.ndarray  # R_c [m]
    contact_wall_stiffness: np.ndarray  # k_im·L_c, L_c the point's share of the pipe [N/m]
    contact_wall_damping: np.ndarray  # c_im·L_c [N·s/m]
    contact_stick_stiffness: np.ndarray  # k_t·L_c [N/m]
    contact_stick_damping: np.ndarray  # c_t = 2 sqrt(k_t J_c)/R_c: critical for the point's torsion [N·s/m]
    fixed: np.ndarray  # bool per DOF: Dirichlet (held at 0)
    vertical_weight: float  # W_v [N]
    station_nodes: np.ndarray  # node index of each lateral sensor station

    @property
    def n_nodes(self) -> int:
        return self.node_x.size

    @property
    def n_contacts(self) -> int:
        """Wall contact points: every node, and the points inside long elements."""
        return self.contact_clearance.size

    @property
    def node_clearance(self) -> np.ndarray:
        return self.contact_clearance[: self.n_nodes]

    @property
    def node_wall_stiffness(self) -> np.ndarray:
        return self.contact_wall_stiffness[: self.n_nodes]

    @property
    def n_dof(self) -> int:
        return self.node_x.size * N_DOF

    @property
    def length(self) -> float:
        return float(self.node_x[-1])

    @property
    def bit_node(self) -> int:
        return self.node_x.size - 1

    def dof(self, node: int, name: str) -> int:
        return node * N_DOF + DOF[name]

    @functools.cached_property
    def geometric_stiffness_units(self) -> np.ndarray:
        """K̂_g of every element, (n_elements, 12, 12): made once, statics asks for it every iteration."""
        units = np.stack([elements.geometric_stiffness_unit(length) for length in self.element_length])
        units.flags.writeable = False
        return units

    def geometric_stiffness(self, axial_force: np.ndarray, q: np.ndarray | None = None) -> np.ndarray:
        """Σ P_e K̂_g,e in band storage: the stress stiffness of a given tension distribution.

        With ``q``, the full tangent of the von Kármán strain ε = (u₂-u₁)/l + qᵀK̂_g q/(2l) beyond
        the linear K: P K̂_g + (EA/l)(a bᵀ + b aᵀ + b bᵀ), a = ∂(u₂-u₁), b = K̂_g q. Statics
        needs it (a sagging string with a free axial end couples strongly); modal analysis and
        the dynamic tangent use P K̂_g alone.
        """
        axial = np.zeros(12)
        axial[0], axial[6] = -1.0, 1.0
        units = self.geometric_stiffness_units
        blocks = axial_force[:, None, None] * units
        if q is not None:
            element_q = np.lib.stride_tricks.sliding_window_view(q, 2 * N_DOF)[::N_DOF]  # (u..θz) of both nodes
            b = np.einsum("eij,ej->ei", units, element_q)
            a = np.broadcast_to(axial, b.shape)
            blocks = blocks + (self.element_axial_stiffness / self.element_length)[:, None, None] * (
                a[:, :, None] * b[:, None, :] + b[:, :, None] * a[:, None, :] + b[:, :, None] * b[:, None, :]
            )
        return banded.assemble(blocks, self.n_dof)


def _node_positions(config: Config) -> tuple[np.ndarray, np.ndarray]:
    total = config.string_length
    breaks = [0.0]
    for section in config.sections:
        breaks.append(breaks[-1] + section.length)
    for section in config.sections:
        for stab in section.stabilisers:
            breaks.append(total - stab.distance_from_bit)
    edges = np.unique(np.round(np.asarray(breaks), 9))
    nodes = [0.0]
    for start, stop in zip(edges[:-1], edges[1:]):
        count = max(1, math.ceil((stop - start) / config.mesh.max_element_length - 1e-9))
        nodes.extend(np.linspace(start, stop, count + 1)[1:])
    x = np.asarray(nodes)
    bounds = np.cumsum([s.length for s in config.sections])
    mid = 0.5 * (x[:-1] + x[1:])
    element_section = np.searchsorted(bounds, mid)
    return x, np.minimum(element_section, len(config.sections) - 1)


def _fluid(config: Config, section: Section) -> dict[str, float]:
    mud = config.mud
    hole = config.well.hole_diameter
    annulus_area = math.pi / 4.0 * (hole**2 - section.outer_diameter**2)
    ratio2 = (hole / section.outer_diameter) ** 2
    confinement = (ratio2 + 1.0) / (ratio2 - 1.0)
    u_in = mud.flow_rate / section.inner_area if section.inner_area > 0 else 0.0
    u_out = mud.flow_rate / annulus_area
    rho = mud.density
    return {
        "added_mass": rho * section.inner_area + confinement * rho * section.outer_area,
        "lateral_damping": 0.5 * mud.skin_friction_coefficient * rho * section.outer_diameter * u_out
        + mud.lateral_damping,
        "rotational_damping": 2.0 * rho * mud.flow_rate * (confinement - 1.0),
        "flow_force": -(rho * section.inner_area * u_in**2 + confinement * rho * annulus_area * u_out**2),
        "axial_drag": 0.5
        * mud.skin_friction_coefficient
        * rho
        * math.pi
        * (section.inner_diameter * u_in**2 - section.outer_diameter * u_out**2),
        "buoyed_weight": config.well.gravity
        * (section.mass_per_length + rho * section.inner_area - rho * section.outer_area),
    }


def _node_pipe_radius(od: np.ndarray, lengths: np.ndarray, tributary: np.ndarray) -> np.ndarray:
    """Outer radius seen by the mud around each node: the adjacent half elements' radii, length-weighted."""
    weighted = np.zeros(tributary.size)
    weighted[:-1] += 0.25 * od * lengths
    weighted[1:] += 0.25 * od * lengths
    return weighted / tributary


def build_model(config: Config) -> DrillstringModel:
    """Mesh the string and assemble everything the time stepper needs."""
    sections = tuple(
        Section(s.outer_diameter, s.inner_diameter, config.material.youngs_modulus, config.material.poisson_ratio,
                config.material.density)
        for s in config.sections
    )
    x, element_section = _node_positions(config)
    n_nodes, n_el = x.size, x.size - 1
    n_dof = n_nodes * N_DOF
    lengths = np.diff(x)
    fluids = [_fluid(config, s) for s in sections]

    mass_blocks, stiffness_blocks, damping_blocks = (np.zeros((n_el, 12, 12)) for _ in range(3))
    force = np.zeros(n_dof)
    spin_inertia = np.zeros((n_el, 4, 4))
    theta1, theta2 = config.damping.mass_coefficient, config.damping.stiffness_coefficient
    for e in range(n_el):
        section, fluid, length = sections[element_section[e]], fluids[element_section[e]], lengths[e]
        k_e = elements.stiffness_matrix(length, section)
        m_e = elements.mass_matrix(length, section, fluid["added_mass"])
        phi = elements.shear_parameter(length, section)
        c_e = theta1 * m_e + theta2 * k_e
        c_lat = elements.planar_translational_mass(length, fluid["lateral_damping"], phi)
        c_lat += elements.planar_rotary_inertia(length, fluid["rotational_damping"], phi)
        c_e[np.ix_(elements.BEND_XY, elements.BEND_XY)] += c_lat
        c_e[np.ix_(elements.BEND_XZ, elements.BEND_XZ)] += elements._FLIP @ c_lat @ elements._FLIP
        mass_blocks[e], stiffness_blocks[e], damping_blocks[e] = m_e, k_e, c_e
        first = e * N_DOF
        spin_inertia[e] = elements.planar_rotary_inertia(length, section.polar_inertia_per_length, phi)
        w = -fluid["buoyed_weight"]  # downward load per metre on v
        force[first + DOF["v"]] += w * length / 2.0
        force[first + DOF["theta_z"]] += w * length**2 / 12.0
        force[first + N_DOF + DOF["v"]] += w * length / 2.0
        force[first + N_DOF + DOF["theta_z"]] -= w * length**2 / 12.0
        force[first + DOF["u"]] += fluid["axial_drag"] * length / 2.0
        force[first + N_DOF + DOF["u"]] += fluid["axial_drag"] * length / 2.0
    mass = banded.assemble(mass_blocks, n_dof)
    stiffness = banded.assemble(stiffness_blocks, n_dof)
    damping = banded.assemble(damping_blocks, n_dof)

    top_section = sections[element_section[0]]
    vertical_mass = config.material.density * top_section.area * config.well.vertical_length
    vertical_weight = fluids[element_section[0]]["buoyed_weight"] * config.well.vertical_length
    banded.add_diagonal(mass, DOF["u"], vertical_mass)
    banded.add_diagonal(mass, DOF["theta_x"], config.top_drive.inertia)
    bit = (n_nodes - 1) * N_DOF
    banded.add_diagonal(mass, bit + DOF["u"], config.bit.mass)
    banded.add_diagonal(mass, bit + DOF["theta_x"], config.bit.inertia)

    tributary = np.zeros(n_nodes)
    tributary[:-1] += lengths / 2.0
    tributary[1:] += lengths / 2.0
    od = np.array([sections[i].outer_diameter for i in element_section])
    contact_diameter = np.maximum(np.r_[od[0], od], np.r_[od, od[-1]])
    total = config.string_length
    for section in config.sections:
        for stab in section.stabilisers:
            node = int(np.argmin(np.abs(x - (total - stab.distance_from_bit))))
            contact_diameter[node] = max(contact_diameter[node], stab.diameter)
    weight_per_length = np.array([fluids[i]["buoyed_weight"] for i in element_section])
    node_weight = np.zeros(n_nodes)
    node_weight[:-1] += weight_per_length * lengths / 2.0
    node_weight[1:] += weight_per_length * lengths / 2.0
    contact = config.contact
    # contact points: m_e interior points cut element e into m_e + 1 spans of h_e <= point_spacing
    inside = np.maximum(np.ceil(lengths / contact.point_spacing - 1e-9).astype(np.int64) - 1, 0)
    span = lengths / (inside + 1)
    point_element = np.repeat(np.arange(n_el), inside)
    point_xi = np.concatenate([np.arange(1, m + 1) / (m + 1) for m in inside]) if inside.any() else np.zeros(0)
    node_share = np.zeros(n_nodes)  # each node's share of the wall: half the span on either side
    node_share[:-1] += span / 2.0
    node_share[1:] += span / 2.0
    share = np.r_[node_share, span[point_element]]
    point_od = od[point_element]
    contact_diameter = np.r_[contact_diameter, point_od]
    weight_per_metre = np.r_[np.maximum(node_weight / tributary, 1e-9), weight_per_length[point_element]]
    stick_per_length = contact.static_friction * weight_per_metre / contact.presliding_displacement
    polar = np.array([sections[i].polar_inertia_per_length for i in element_section])
    torsion_inertia = np.r_[mass[0, DOF["theta_x"] :: N_DOF], polar[point_element] * span[point_element]]

    fixed = np.zeros(n_dof, dtype=bool)
    for node in (0, n_nodes - 1):
        fixed[node * N_DOF + DOF["v"]] = True
        fixed[node * N_DOF + DOF["w"]] = True

    stations = config.output.stations
    targets = (np.arange(stations) + 0.5) / stations * x[-1]
    station_nodes = np.array([int(np.argmin(np.abs(x - t))) for t in targets])

    return DrillstringModel(
        config=config,
        node_x=x,
        element_section=element_section,
        sections=sections,
        element_length=lengths,
        element_axial_stiffness=np.array([sections[i].axial_stiffness for i in element_section]),
        element_flow_force=np.array([fluids[i]["flow_force"] for i in element_section]),
        element_spin_inertia=spin_inertia,
        mass=mass,
        stiffness=stiffness,
        damping=damping,
        constant_force=force,
        node_tributary=tributary,
        node_pipe_radius=_node_pipe_radius(od, lengths, tributary),
        node_buoyed_weight=node_weight,
        contact_element=point_element,
        contact_xi=point_xi,
        contact_clearance=0.5 * (config.well.hole_diameter - contact_diameter),
        contact_radius=0.5 * contact_diameter,
        contact_wall_stiffness=contact.wall_stiffness * share,
        contact_wall_damping=contact.wall_damping * share,
        contact_stick_stiffness=stick_per_length * share,
        contact_stick_damping=2.0 * np.sqrt(stick_per_length * share * torsion_inertia) / (0.5 * contact_diameter),
        fixed=fixed,
        vertical_weight=vertical_weight,
        station_nodes=station_nodes,
    )
