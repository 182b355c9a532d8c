"""The typed bundles the physics kernels take, and the one place that builds them.

A kernel takes a handful of these instead of dozens of loose arrays (numba compiles
``typing.NamedTuple`` s as structs, so a field access costs nothing):

* :class:`StringArrays` — what the mesh fixes for a run, per element and per node;
* :class:`Parameters` — the named scalar parameters (``params.contact.mu_k``,
  ``params.drive.kp``, ``params.rock.eps``), grouped as the config groups them;
* :class:`StepState` — everything a step evolves (the committed state and a trial share it);
* :class:`RockSurface` — the ring buffer of the surface the bit left (RGD depth of cut).

The commands in force travel as a short float vector indexed by ``C_*`` (the simulator writes
it between batches); the bit's and the drive's few scalar states as vectors indexed by
``B_*`` / ``D_*``, so a kernel can update them in place.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from drill_sim.config import BitLaw, Config, Rheology
from drill_sim.physics.dofs import N_DOF, TX, U
from drill_sim.physics.model import DrillstringModel

# --- closed choices of the bit law (BitParameters.law) ---------------------------------------
BIT_RGD = 0  # Richard-Germay-Detournay: cutting + wear flats, delayed depth of cut
BIT_VW = 1  # velocity-weakening friction on a rock face of finite stiffness

# --- closed choices of the mud's shear law (MudParameters.rheology) ---------------------------
MUD_NONE = 0
MUD_NEWTONIAN = 1
MUD_BINGHAM = 2
MUD_POWER_LAW = 3
_RHEOLOGY = {Rheology.NONE: MUD_NONE, Rheology.NEWTONIAN: MUD_NEWTONIAN, Rheology.BINGHAM: MUD_BINGHAM,
             Rheology.POWER_LAW: MUD_POWER_LAW}

# --- commands in force during a step (float64 vector) ---------------------------------------
C_SPEED = 0  # ω_cmd, the drive's speed setpoint [rad/s]
C_TORQUE = 1  # motor torque command [N·m]
C_HOOK = 2  # hook load applied this step, after the rate limit [N]
C_MODE = 3  # drive mode: 0 speed loop, 1 torque command
C_HOOK_TARGET = 4  # hook load setpoint the applied hook load moves toward [N]
C_WOB_TARGET = 5  # WOB set-point of the autodriller [N]; NaN: off (the hook load is commanded)
C_COUNT = 6
MODE_SPEED = 0.0
MODE_TORQUE = 1.0

# --- bit state (float64 vector) --------------------------------------------------------------
B_TORQUE = 0  # elastic part of the bit's stick torque (resisting forward rotation positive) [N·m]
B_STUCK = 1  # 1.0 while the bit's stick spring holds
B_ROCK = 2  # rock face position under the bit (velocity-weakening law) [m]
B_REGIME = 3  # BitRegime value
B_WOB = 4  # weight on bit [N]
B_TOB = 5  # torque on bit [N·m]
B_DOC = 6  # depth of cut per revolution d [m]
B_PRE_SLOPE = 7  # surface slope dU/dΦ before the oldest stored sample (steady pre-history) [m/rad]
B_COUNT = 8

# --- drive state (float64 vector) ------------------------------------------------------------
D_INTEGRAL = 0  # ∫(ω_cmd - ω_td) dt of the speed loop [rad]
D_MOTOR = 1  # motor torque applied [N·m]
D_COUNT = 2

# --- rock-surface ring buffer bookkeeping (int64 vector RockSurface.meta) --------------------
HIST_START = 0
HIST_COUNT = 1

SURFACE_SAMPLES = 4096  # samples of the rock surface; with SURFACE_RESOLUTION they span > 2π/n_b
SURFACE_RESOLUTION = 512  # samples per blade pitch 2π/n_b


class StringArrays(NamedTuple):
    """What the mesh fixes for a run (:class:`~drill_sim.physics.model.DrillstringModel` arrays)."""

    element_length: np.ndarray  # l_e [m]
    axial_stiffness: np.ndarray  # EA per element [N]
    flow_force: np.ndarray  # constant effective-tension change from the mud flow per element [N]
    spin_inertia: np.ndarray  # (n_el, 4, 4) R = ρI_p ∫ψᵀψ dx, the gyroscopic block [kg·m]
    # per wall contact point: the nodes first, then the points inside long elements (model.py)
    clearance: np.ndarray  # radial clearance δ [m]
    contact_radius: np.ndarray  # R_c, the arm of wall friction torque [m]
    wall_stiffness: np.ndarray  # k_im L_c [N/m]
    wall_damping: np.ndarray  # c_im L_c [N·s/m]
    stick_stiffness: np.ndarray  # k_t L_c, the wall stick spring [N/m]
    stick_damping: np.ndarray  # c_t, critical for the point's torsion [N·s/m]
    point_element: np.ndarray  # element holding each interior contact point (int64)
    point_xi: np.ndarray  # its position in that element, ξ in (0, 1) from the element's first node
    constant_force: np.ndarray  # f_ext: gravity and flow drag per DOF [N, N·m]
    fixed: np.ndarray  # bool per DOF: Dirichlet, held at 0
    bit_dof: int  # index of the bit node's u; its θx is bit_dof + TX
    tributary: np.ndarray  # L_i, length of string each node stands for [m]


class ContactParameters(NamedTuple):
    """Wall friction (config ``contact.*``)."""

    mu_s: float  # static friction coefficient μ_s [-]
    mu_k: float  # kinetic friction coefficient μ_k [-]
    stribeck_speed: float = 0.0  # v_s of the sliding friction μ_k + (μ_s - μ_k) exp(-|v|/v_s) [m/s]; 0: μ_k at once


class DriveParameters(NamedTuple):
    """Top drive and hoist (config ``top_drive.*``, the vertical section)."""

    kp: float  # speed-loop proportional gain K_p [N·m·s/rad]
    ki: float  # speed-loop integral gain K_i [N·m/rad]
    max_torque: float  # motor torque limit T_max [N·m]
    hook_load_rate: float  # slew rate of the applied hook load [N/s]
    vertical_weight: float  # buoyed weight of the lumped vertical string W_v [N]
    autodriller_gain: float  # K_ad of dHL/dt = K_ad (WOB - WOB_cmd) [1/s]
    max_hook_load: float = math.inf  # the largest hook load the autodriller may ask for [N] (stepping.limits)


class BitParameters(NamedTuple):
    """The bit (config ``bit.*``) and the regularisation of its stick regime."""

    law: int  # BIT_RGD or BIT_VW
    blades: float  # number of blades n_b [-]
    radius: float  # bit radius a [m]
    stick_stiffness: float  # k_b, torsional stick spring [N·m/rad]
    stick_damping: float  # c_b = 2 sqrt(k_b J_bit), critical [N·m·s/rad]
    surface_step: float  # bit angle between stored rock-surface samples [rad]


class RockParameters(NamedTuple):
    """RGD bit-rock law (config ``bit.rgd.*``; paper eqs 12-16)."""

    eps: float  # intrinsic specific energy ε [Pa]
    zeta: float  # cutting-force orientation ζ [-]
    sigma: float  # wear-flat contact strength σ [Pa]
    wear_flat_length: float  # ℓ [m]
    mu: float  # bit-rock friction μ [-]
    gamma: float  # bit geometry number γ [-]
    ramp_depth: float  # depth of cut d_f over which the wear-flat contact builds up [m]


class WeakeningParameters(NamedTuple):
    """Velocity-weakening bit law (config ``bit.velocity_weakening.*``)."""

    mu_s: float  # static bit friction [-]
    mu_k: float  # kinetic bit friction [-]
    stribeck_speed: float  # ω_s of μ(Ω) = μ_k + (μ_s - μ_k) exp(-|Ω|/ω_s) [rad/s]
    rock_stiffness: float  # k_r, axial stiffness of the rock face [N/m]
    drillability: float  # advance of the rock face per revolution and newton [m/(N·rev)]


class MudParameters(NamedTuple):
    """Viscous torque and drag of the mud on the moving pipe (config ``mud.*``; docs/model.md §8).

    The scalars are the config's; the arrays are the per-metre coefficients of each node's
    annulus (pipe radius R around the node, hole radius R_h) that :func:`mud_parameters` works
    out once, so a force pass does no logarithm or power that only the geometry decides.
    """

    rheology: int  # MUD_NONE, MUD_NEWTONIAN, MUD_BINGHAM or MUD_POWER_LAW
    plastic_viscosity: float  # μ_p (Bingham) or μ (Newtonian) [Pa·s]
    yield_point: float  # τ_y [Pa]
    consistency: float  # K [Pa·sⁿ]
    flow_index: float  # n [-]
    yield_speed: float  # Ω_y, below which the yield/power-law torque ramps linearly to zero [rad/s]
    # per node: t(Ω) = torque_coefficient·Ω (Newtonian), torque_coefficient·Ω + full_yield_torque once
    # the whole gap shears (Bingham), torque_coefficient·Ωⁿ (power law) [N·m·s/m, resp. N·m·sⁿ/m]
    torque_coefficient: np.ndarray
    full_yield_torque: np.ndarray  # Bingham: 4π τ_y ln(R_h/R) / (R⁻² - R_h⁻²) [N·m/m]
    plug_torque: np.ndarray  # Bingham: 2π τ_y R², the torque per metre that just yields the mud at the pipe [N·m/m]
    full_shear_speed: np.ndarray  # Bingham: Ω above which the whole gap flows (no plug at the hole wall) [rad/s]
    plug_rate: float  # Bingham: 2 μ_p / τ_y, T = plug_rate Ω in the plug regime's x - 1 - ln x = T [s]
    # axial drag c_a per metre: drag_coefficient (Newtonian, Bingham), drag_coefficient·Ω^(n-1) (power law)
    drag_coefficient: np.ndarray


def mud_parameters(rheology: int, plastic_viscosity: float, yield_point: float, consistency: float,
                   flow_index: float, yield_speed: float, radius: np.ndarray, hole: float) -> MudParameters:
    """The mud's bundle for pipes of outer radius ``radius`` (one per node) in a hole of radius ``hole``.

    The geometry-only factors of the exact concentric Couette solutions
    (:func:`drill_sim.physics._kernels.couette_flow` uses them):

    * Newtonian: t = 4π μ Ω R² R_h² / (R_h² - R²);
    * Bingham, whole gap sheared: t = 4π (μ_p Ω + τ_y ln(R_h/R)) / (R⁻² - R_h⁻²), which holds
      for Ω ≥ τ_y (x_h - 1 - ln x_h) / (2 μ_p), x_h = (R_h/R)²; below, a plug at the hole wall
      and t = 2π τ_y R² x with x from x - 1 - ln x = 2 μ_p Ω / τ_y;
    * power law: t = 2π K [2Ω / (n (R^(-2/n) - R_h^(-2/n)))]ⁿ;
    * axial drag 2π μ_app / ln(R_h/R), μ_app the plastic viscosity (Newtonian, Bingham) or the
      power law's apparent viscosity K γ̇_wⁿ⁻¹ at the pipe wall, γ̇_w = 2Ω R^(-2/n) / (n (R^(-2/n) - R_h^(-2/n))).
    """
    radius = np.asarray(radius, dtype=float)
    log_gap = np.log(hole / radius)
    shear_gap = 4.0 * math.pi / (radius ** -2.0 - hole ** -2.0)  # 4π R² R_h² / (R_h² - R²) [m²]
    zeros = np.zeros_like(radius)
    full_yield, plug, full_speed, plug_rate = zeros, zeros, zeros, 0.0
    if rheology == MUD_POWER_LAW:
        n = flow_index
        gap = radius ** (-2.0 / n) - hole ** (-2.0 / n)
        torque = 2.0 * math.pi * consistency * (2.0 / (n * gap)) ** n
        drag = 2.0 * math.pi * consistency * (2.0 * radius ** (-2.0 / n) / (n * gap)) ** (n - 1.0) / log_gap
    else:
        torque = shear_gap * plastic_viscosity
        drag = 2.0 * math.pi * plastic_viscosity / log_gap
        if rheology == MUD_BINGHAM:
            full_yield = shear_gap * yield_point * log_gap
            plug = 2.0 * math.pi * yield_point * radius ** 2
            plug_rate = 2.0 * plastic_viscosity / yield_point if yield_point > 0.0 else 0.0
            x_hole = (hole / radius) ** 2
            full_speed = (yield_point * (x_hole - 1.0 - np.log(x_hole)) / (2.0 * plastic_viscosity)
                          if plastic_viscosity > 0.0 else np.full_like(radius, math.inf))
    return MudParameters(rheology=rheology, plastic_viscosity=plastic_viscosity, yield_point=yield_point,
                         consistency=consistency, flow_index=flow_index, yield_speed=yield_speed,
                         torque_coefficient=torque, full_yield_torque=full_yield, plug_torque=plug,
                         full_shear_speed=full_speed, plug_rate=plug_rate, drag_coefficient=drag)


class Parameters(NamedTuple):
    """Every named scalar parameter a kernel reads."""

    contact: ContactParameters
    drive: DriveParameters
    bit: BitParameters
    rock: RockParameters
    weakening: WeakeningParameters
    mud: MudParameters


class StepState(NamedTuple):
    """Everything one step evolves; the committed state and a step's trial are both one."""

    q: np.ndarray  # displacements, node-major [m, rad]
    v: np.ndarray  # velocities [m/s, rad/s]
    a: np.ndarray  # accelerations [m/s², rad/s²]
    g: np.ndarray  # net non-inertial force K q + C v + f_nl - f_ext [N, N·m] (HHT needs it)
    wall_force: np.ndarray  # (n_contacts, 2) elastic wall friction force (circumferential, axial) [N]
    wall_stuck: np.ndarray  # (n_contacts,) int8: 1 while the contact's stick spring holds
    normal: np.ndarray  # (n_contacts,) wall normal force [N]; the first n_nodes at the nodes
    axial_force: np.ndarray  # (n_el,) effective tension [N]
    bit: np.ndarray  # B_* vector
    drive: np.ndarray  # D_* vector


class RockSurface(NamedTuple):
    """Ring buffer of the rock surface the blades left, as axial position over bit angle."""

    angle: np.ndarray  # bit angle Φ of each sample [rad], increasing
    position: np.ndarray  # axial position U of the surface there [m]
    meta: np.ndarray  # int64 (HIST_START, HIST_COUNT)


def string_arrays(model: DrillstringModel) -> StringArrays:
    """The model's per-element and per-node arrays as the kernels take them."""
    return StringArrays(
        element_length=model.element_length, axial_stiffness=model.element_axial_stiffness,
        flow_force=model.element_flow_force, spin_inertia=model.element_spin_inertia,
        clearance=model.contact_clearance, contact_radius=model.contact_radius,
        wall_stiffness=model.contact_wall_stiffness, wall_damping=model.contact_wall_damping,
        stick_stiffness=model.contact_stick_stiffness, stick_damping=model.contact_stick_damping,
        point_element=model.contact_element, point_xi=model.contact_xi,
        constant_force=model.constant_force, fixed=model.fixed, bit_dof=model.bit_node * N_DOF + U,
        tributary=model.node_tributary,
    )


def parameters(config: Config, model: DrillstringModel) -> Parameters:
    """The config's scalar parameters, named, in SI units.

    The bit's stick spring gets the damping that makes it critical for the bit's polar inertia
    (the set-valued stick regime is regularised; an undamped spring would ring and break loose
    early: found by the torsional-pendulum closed-form test).
    """
    c, bit, rgd, vw, td = config.contact, config.bit, config.bit.rgd, config.bit.velocity_weakening, config.top_drive
    mud = config.mud
    bit_inertia = model.mass[0, model.bit_node * N_DOF + TX]
    return Parameters(
        contact=ContactParameters(mu_s=c.static_friction, mu_k=c.kinetic_friction, stribeck_speed=c.stribeck_speed),
        drive=DriveParameters(kp=td.speed_kp, ki=td.speed_ki, max_torque=td.max_torque,
                              hook_load_rate=td.hook_load_rate, vertical_weight=model.vertical_weight,
                              autodriller_gain=td.autodriller_gain),
        bit=BitParameters(
            law=BIT_VW if bit.law is BitLaw.VELOCITY_WEAKENING else BIT_RGD, blades=float(bit.blades),
            radius=bit.radius, stick_stiffness=bit.stick_stiffness,
            stick_damping=2.0 * math.sqrt(bit.stick_stiffness * bit_inertia),
            surface_step=2.0 * math.pi / bit.blades / SURFACE_RESOLUTION,
        ),
        rock=RockParameters(eps=rgd.intrinsic_specific_energy, zeta=rgd.cutting_orientation,
                            sigma=rgd.contact_strength, wear_flat_length=rgd.wear_flat_length, mu=rgd.friction,
                            gamma=rgd.geometry_number, ramp_depth=rgd.contact_ramp_depth),
        weakening=WeakeningParameters(mu_s=vw.static_friction, mu_k=vw.kinetic_friction,
                                      stribeck_speed=vw.stribeck_speed, rock_stiffness=vw.rock_stiffness,
                                      drillability=vw.drillability),
        mud=mud_parameters(_RHEOLOGY[mud.rheology], mud.plastic_viscosity, mud.yield_point, mud.consistency,
                           mud.flow_index, mud.yield_speed, model.node_pipe_radius, 0.5 * config.well.hole_diameter),
    )


def new_step_state(model: DrillstringModel) -> StepState:
    """A zeroed :class:`StepState` sized for ``model``."""
    n, nn, ne = model.n_dof, model.n_contacts, model.element_length.size
    return StepState(q=np.zeros(n), v=np.zeros(n), a=np.zeros(n), g=np.zeros(n), wall_force=np.zeros((nn, 2)),
                     wall_stuck=np.zeros(nn, dtype=np.int8), normal=np.zeros(nn), axial_force=np.zeros(ne),
                     bit=np.zeros(B_COUNT), drive=np.zeros(D_COUNT))


def copy_state(state: StepState) -> StepState:
    return StepState(*(np.copy(field) for field in state))


def new_rock_surface(size: int = SURFACE_SAMPLES) -> RockSurface:
    """An empty surface history holding one sample (the caller sets it)."""
    return RockSurface(angle=np.zeros(size), position=np.zeros(size), meta=np.array([0, 1], dtype=np.int64))


def new_commands() -> np.ndarray:
    commands = np.zeros(C_COUNT)
    commands[C_WOB_TARGET] = np.nan
    return commands


__all__ = [
    "BIT_RGD", "BIT_VW", "BitParameters", "ContactParameters", "DriveParameters", "MudParameters", "Parameters",
    "RockParameters", "RockSurface", "StepState", "StringArrays", "WeakeningParameters", "copy_state", "mud_parameters",
    "new_commands", "new_rock_surface", "new_step_state", "parameters", "string_arrays",
]
