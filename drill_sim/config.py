"""Typed, validated configuration of a simulated rig, loaded from YAML.

Every parameter is declared once here with its symbol, unit, meaning and default; the README's
parameter table is generated from these declarations (``drill-sim params``). The models are
frozen pydantic models with ``extra='forbid'``, so a misspelt key, a wrong type or a
physically impossible value (a negative length, ID >= OD, a pipe wider than the hole) is
refused with one line that names the key and the reason (:class:`ConfigError`).

Hostile input is refused the same way: a boolean where a number goes (YAML 1.1 reads
``yes``/``on``/``true`` as booleans, and pydantic would take True as 1.0), a non-finite number
(``.inf``, ``nan``), a file that is not UTF-8 text, and a rig the machine cannot simulate: a
time step below :data:`MIN_TIME_STEP` or a mesh above :data:`MAX_ELEMENTS` elements, with the
estimated memory and speed in the message. YAML is read with booleans limited to
``true``/``false`` and ``1e5`` read as a number (the YAML 1.2 rules), so ``name: on`` stays a
string and ``length: 1e3`` a number.

All values are SI; the only conversion happens at this edge (none so far: YAML holds SI).
"""

from __future__ import annotations

import copy
import math
import re
from enum import Enum
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, ValidationInfo, field_validator, model_validator

from drill_sim.errors import ConfigError


def param(default: Any, unit: str, symbol: str, doc: str, **constraints: Any) -> Any:
    """A documented config field: default, unit, symbol and meaning, plus pydantic bounds."""
    return Field(default, description=doc, json_schema_extra={"unit": unit, "symbol": symbol}, **constraints)


#: Smallest ``solver.time_step`` [s]: below it a simulated second takes > 10^5 steps.
MIN_TIME_STEP = 1e-5
#: Largest mesh [elements]: above it memory, assembly and step time leave no usable simulator.
MAX_ELEMENTS = 20_000
# Cost model of the estimates in the refusals (drill-sim bench on the 2-core VM of the README):
STEP_US_BASE, STEP_US_PER_ELEMENT = 60.0, 0.46  # wall µs per time step: base + per element
MEMORY_MIB_BASE, MEMORY_KIB_PER_ELEMENT = 180.0, 11.0  # resident set of a built simulator
ASSEMBLY_MS_PER_ELEMENT = 5.0  # building the model (Python loop over elements)


def step_time_estimate(elements: int) -> float:
    """Estimated wall time of one time step [s] on a mesh of ``elements`` elements."""
    return (STEP_US_BASE + STEP_US_PER_ELEMENT * elements) * 1e-6


def _wall_text(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.3g} s"
    if seconds < 7200:
        return f"{seconds / 60:.3g} min"
    return f"{seconds / 3600:.3g} h"


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=False, validate_default=True, allow_inf_nan=False)

    @field_validator("*", mode="before")
    @classmethod
    def _refuse_booleans(cls, value: Any, info: ValidationInfo) -> Any:
        annotation = cls.model_fields[info.field_name].annotation if info.field_name else None
        if isinstance(value, bool) and annotation in (float, int, float | None, int | None):
            raise ValueError(f"{value!r} is a boolean, not a number")
        return value


class Material(_Model):
    """Pipe steel (or the lab rig's polymer)."""

    youngs_modulus: float = param(210e9, "Pa", "E", "Young's modulus", gt=0)
    poisson_ratio: float = param(0.3, "-", "ν", "Poisson's ratio; G = E/(2(1+ν))", gt=-1, lt=0.5)
    density: float = param(7850.0, "kg/m³", "ρ_s", "pipe material density", gt=0)


class Stabiliser(_Model):
    """A near-gauge stabiliser: reduced clearance and a larger contact radius at one node."""

    distance_from_bit: float = param(..., "m", "x_s", "distance of the stabiliser above the bit", ge=0)
    diameter: float = param(..., "m", "D_s", "blade diameter (contact diameter)", gt=0)


class PipeSection(_Model):
    """One run of pipe of uniform cross-section, listed from the top of the horizontal section."""

    name: str = param("pipe", "-", "-", "label shown in outputs and mode tables")
    length: float = param(..., "m", "L_k", "section length", gt=0)
    outer_diameter: float = param(..., "m", "D_o", "outer diameter", gt=0)
    inner_diameter: float = param(..., "m", "D_i", "inner (bore) diameter", ge=0)
    stabilisers: tuple[Stabiliser, ...] = param((), "-", "-", "stabilisers in this section")

    @model_validator(mode="after")
    def _bore_inside_pipe(self) -> PipeSection:
        if self.inner_diameter >= self.outer_diameter:
            raise ValueError(
                f"inner_diameter {self.inner_diameter} m must be smaller than outer_diameter {self.outer_diameter} m"
            )
        return self


class Well(_Model):
    """The borehole: a straight horizontal section below a vertical part lumped as a weight."""

    hole_diameter: float = param(0.2159, "m", "D_h", "borehole diameter (8½ in)", gt=0)
    vertical_length: float = param(
        2000.0,
        "m",
        "L_v",
        "length of the vertical part above the horizontal section; its buoyed weight W_v pushes "
        "the horizontal string (force at the top = W_v - hook load) and its mass is lumped at the top node",
        ge=0,
    )
    gravity: float = param(9.81, "m/s²", "g", "gravitational acceleration", ge=0)


class Mesh(_Model):
    max_element_length: float = param(10.0, "m", "l_max", "longest finite element allowed", gt=0)


class Rheology(str, Enum):
    """Shear law of the mud for the viscous torque and drag on the moving pipe (docs/model.md §8)."""

    NONE = "none"  # no viscous torque or drag of the mud on the pipe's own motion
    NEWTONIAN = "newtonian"  # τ = μ γ̇, μ = mud.plastic_viscosity
    BINGHAM = "bingham"  # τ = τ_y + μ_p γ̇ where it flows (drillers' PV and YP)
    POWER_LAW = "power_law"  # τ = K γ̇ⁿ


class Mud(_Model):
    """Drilling fluid: buoyancy, added mass, damping and axial drag (paper eqs 17-25), and the
    viscous torque and drag of the mud on the rotating, sliding pipe (annular Couette flow)."""

    density: float = param(1200.0, "kg/m³", "ρ_f", "mud density (the heaviest drilling muds are ~2600)", ge=0, le=3000)
    flow_rate: float = param(0.02, "m³/s", "Q", "circulation rate (pipe bore down, annulus up)", ge=0)
    skin_friction_coefficient: float = param(
        0.005, "-", "C_f", "Fanning skin-friction coefficient of the annular flow on the pipe (axial drag)", ge=0
    )
    lateral_damping: float = param(
        200.0, "N·s/m²", "c_f", "viscous lateral damping of the mud per metre of pipe (eq 23's k)", ge=0
    )
    rheology: Rheology = param(
        Rheology.NONE, "-", "-", "shear law for the viscous torque and axial drag on the moving pipe: none, newtonian, "
        "bingham (plastic_viscosity, yield_point) or power_law (consistency, flow_index)"
    )
    plastic_viscosity: float = param(
        0.02, "Pa·s", "μ_p", "plastic viscosity PV (Bingham), or the viscosity μ (Newtonian); 20 cP", ge=0
    )
    yield_point: float = param(7.0, "Pa", "τ_y", "yield point YP (Bingham); 7 Pa ≈ 15 lbf/100 ft²", ge=0)
    consistency: float = param(0.5, "Pa·sⁿ", "K", "consistency index K (power law)", ge=0)
    flow_index: float = param(0.6, "-", "n", "flow behaviour index n (power law; < 1 shear-thinning)", gt=0, le=2)
    yield_speed: float = param(
        0.05, "rad/s", "Ω_y", "regularisation of the yield stress's static torque (Bingham): the torque ramps "
        "linearly to the yield value over |Ω| < Ω_y", gt=0
    )


class Contact(_Model):
    """Pipe-borehole contact (eq 9) and wall friction (eq 10, read as docs/model.md §11-12 says)."""

    wall_stiffness: float = param(
        5e6, "N/m²", "k_im", "penalty stiffness of the wall per metre of pipe (force per penetration per length)", gt=0
    )
    wall_damping: float = param(2e3, "N·s/m²", "c_im", "contact damping per metre, acts only while penetrating", ge=0)
    static_friction: float = param(0.35, "-", "μ_s", "static wall friction coefficient", ge=0)
    kinetic_friction: float = param(0.25, "-", "μ_k", "kinetic wall friction coefficient", ge=0)
    presliding_displacement: float = param(
        2e-4,
        "m",
        "s_0",
        "tangential elastic displacement of a stuck contact at full static friction under its own buoyed weight; "
        "sets the stick spring k_t = μ_s w_b / s_0",
        gt=0,
    )
    stribeck_speed: float = param(
        0.0,
        "m/s",
        "v_s",
        "Stribeck speed of the wall friction: a sliding contact carries μ_k + (μ_s - μ_k) exp(-|v|/v_s), v its slip "
        "speed, so friction weakens with speed instead of dropping to μ_k at once; 0: the drop at once",
        ge=0,
    )
    point_spacing: float = param(
        10.0,
        "m",
        "l_c",
        "longest pipe between wall contact points: an element longer than this also touches the wall at points "
        "inside it (its deflection interpolated), so a coarse mesh still holds the pipe on the wall",
        gt=0,
    )

    @model_validator(mode="after")
    def _static_not_below_kinetic(self) -> Contact:
        if self.static_friction < self.kinetic_friction:
            raise ValueError(
                f"static_friction {self.static_friction} must be >= kinetic_friction {self.kinetic_friction}"
            )
        return self


class DriveMode(str, Enum):
    SPEED = "speed"  # the drive's own PI speed loop tracks a speed command
    TORQUE = "torque"  # the motor torque is commanded directly


class TopDrive(_Model):
    """Top drive: inertia, motor limit, its PI speed loop, and the hook."""

    inertia: float = param(500.0, "kg·m²", "J_td", "rotating inertia of motor, gearbox and quill", gt=0)
    max_torque: float = param(60e3, "N·m", "T_max", "motor torque limit (both directions)", gt=0)
    speed_kp: float = param(3e4, "N·m·s/rad", "K_p", "proportional gain of the drive's speed loop", ge=0)
    speed_ki: float = param(1.5e5, "N·m/rad", "K_i", "integral gain of the drive's speed loop", ge=0)
    mode: DriveMode = param(DriveMode.SPEED, "-", "-", "speed: PI loop on speed_cmd; torque: motor torque = torque_cmd")
    max_speed: float = param(30.0, "rad/s", "ω_max", "largest speed command accepted", gt=0)
    initial_speed_cmd: float = param(0.0, "rad/s", "ω_cmd,0", "speed command at t = 0", ge=0)
    initial_hook_load: float = param(
        950e3, "N", "HL_0", "hook load at t = 0 (sets the initial WOB: W_v - HL_0 plus flow drag)", ge=0
    )
    hook_load_rate: float = param(50e3, "N/s", "dHL/dt", "rate limit of the hook load following its command", gt=0)
    initial_wob: float | None = param(
        None, "N", "W_0", "WOB set-point at t = 0: the autodriller holds it by moving the hook load (initial_hook_load "
        "is then derived); unset: the hook load is commanded", ge=0
    )
    autodriller_gain: float = param(
        0.5, "1/s", "K_ad", "integral gain of the autodriller's WOB loop, dHL/dt = K_ad (WOB - WOB_cmd), limited by "
        "hook_load_rate", gt=0
    )
    max_hook_load: float = param(
        4.45e6,
        "N",
        "HL_max",
        "rig capacity: the largest hook load commanded or set at start (default 500 short tons); a command is "
        "also refused above lift-off (W_v) plus the string's whole buoyed weight",
        gt=0,
    )

    @model_validator(mode="after")
    def _initial_load_within_capacity(self) -> TopDrive:
        if self.initial_hook_load > self.max_hook_load:
            raise ValueError(
                f"initial_hook_load {self.initial_hook_load:g} N exceeds max_hook_load {self.max_hook_load:g} N"
            )
        return self


class BitLaw(str, Enum):
    RGD = "rgd"  # Richard-Germay-Detournay: cutting + wear flats, delayed depth of cut (the paper)
    VELOCITY_WEAKENING = "velocity_weakening"  # Stribeck-type static/kinetic bit friction


class Rgd(_Model):
    """Richard-Germay-Detournay bit-rock law (paper eqs 12-16)."""

    intrinsic_specific_energy: float = param(80e6, "Pa", "ε", "energy to cut a unit volume of rock", gt=0)
    cutting_orientation: float = param(0.7, "-", "ζ", "ratio of vertical to horizontal cutting force", gt=0)
    contact_strength: float = param(60e6, "Pa", "σ", "contact stress under the wear flats", ge=0)
    wear_flat_length: float = param(6e-3, "m", "ℓ", "total wear-flat length per blade set", ge=0)
    friction: float = param(0.6, "-", "μ", "bit-rock friction coefficient at the wear flats", ge=0)
    geometry_number: float = param(1.0, "-", "γ", "bit geometry number (spatial orientation of the flats)", gt=0)
    contact_ramp_depth: float = param(
        2e-4,
        "m",
        "d_f",
        "depth of cut over which the wear-flat force builds from 0 to aℓσ (regularises the on-bottom jump)",
        gt=0,
    )


class VelocityWeakening(_Model):
    """Velocity-weakening bit friction: T = ½γ a W μ(Ω), μ = μ_k + (μ_s - μ_k) exp(-|Ω|/Ω_s)."""

    static_friction: float = param(0.8, "-", "μ_sb", "bit friction at rest", ge=0)
    kinetic_friction: float = param(0.5, "-", "μ_kb", "bit friction at high speed", ge=0)
    stribeck_speed: float = param(1.0, "rad/s", "Ω_s", "decay speed of the friction from static to kinetic", gt=0)
    rock_stiffness: float = param(5e8, "N/m", "k_r", "axial stiffness of the rock face under the bit", gt=0)
    drillability: float = param(
        5e-8, "m/(N·rev)", "K_d", "depth of cut per revolution per newton of WOB (ROP = K_d W Ω/2π)", ge=0
    )


class Bit(_Model):
    law: BitLaw = param(BitLaw.RGD, "-", "-", "bit-rock law: rgd (the paper) or velocity_weakening")
    radius: float = param(0.10795, "m", "a", "bit radius", gt=0)
    blades: int = param(5, "-", "n_b", "number of blades", ge=1, le=64)
    mass: float = param(100.0, "kg", "m_b", "bit mass lumped at the last node", ge=0)
    inertia: float = param(0.5, "kg·m²", "J_b", "bit polar inertia lumped at the last node", ge=0)
    initial_standoff: float = param(
        0.0,
        "m",
        "h_0",
        "distance between bit and rock at t = 0; 0 starts on bottom with the static WOB, > 0 starts off bottom "
        "with the hook carrying the string (initial_hook_load is then ignored)",
        ge=0,
    )
    stick_stiffness: float = param(
        2e5, "N·m/rad", "k_b", "torsional stiffness of the stuck bit (elasto-plastic stick spring)", gt=0
    )
    rgd: Rgd = Rgd()
    velocity_weakening: VelocityWeakening = VelocityWeakening()


class Damping(_Model):
    """Rayleigh damping C = Θ₁ M + Θ₂ K (eq 28), on top of the fluid damping."""

    mass_coefficient: float = param(0.01, "1/s", "Θ₁", "mass-proportional Rayleigh coefficient", ge=0)
    stiffness_coefficient: float = param(2e-4, "s", "Θ₂", "stiffness-proportional Rayleigh coefficient", ge=0)


class Integrator(str, Enum):
    HHT = "hht"  # Hilber-Hughes-Taylor α: second order, damps spurious high modes
    NEWMARK = "newmark"  # average acceleration (α = 0): second order, no numerical damping


class Solver(_Model):
    time_step: float = param(
        2e-3, "s", "Δt", "integration time step (the default passes the convergence tests)", gt=0, le=0.05
    )
    integrator: Integrator = param(Integrator.HHT, "-", "-", "implicit scheme: hht or newmark")
    hht_alpha: float = param(-0.05, "-", "α", "HHT parameter in [-1/3, 0]; 0 is Newmark average acceleration", ge=-1 / 3, le=0)
    tolerance: float = param(
        1e-5, "-", "tol", "Newton convergence: largest residual relative to the force scale (the larger of WOB and nodal weight)", gt=0
    )
    max_iterations: int = param(30, "-", "-", "Newton iterations before the step is declared failed", ge=2, le=1000)


class Output(_Model):
    rate: float = param(100.0, "Hz", "f_out", "output (recording/publishing) rate", ge=0.01, le=100e3)
    stations: int = param(5, "-", "n_st", "lateral sensor stations, spread evenly along the string", ge=1, le=1000)
    stick_speed: float = param(0.1, "rad/s", "Ω_stick", "bit speed below which the bit counts as stuck", gt=0)


class Config(_Model):
    """A whole simulated rig."""

    material: Material = Material()
    well: Well = Well()
    sections: tuple[PipeSection, ...] = param(
        (
            PipeSection(name="drill_pipe", length=2700.0, outer_diameter=0.127, inner_diameter=0.076),
            PipeSection(name="heavy_weight", length=150.0, outer_diameter=0.127, inner_diameter=0.0762),
            PipeSection(name="collars", length=150.0, outer_diameter=0.1651, inner_diameter=0.0714),
        ),
        "-",
        "-",
        "pipe sections from the top of the horizontal section to the bit",
        min_length=1,
    )
    mesh: Mesh = Mesh()
    mud: Mud = Mud()
    contact: Contact = Contact()
    top_drive: TopDrive = TopDrive()
    bit: Bit = Bit()
    damping: Damping = Damping()
    solver: Solver = Solver()
    output: Output = Output()

    @model_validator(mode="after")
    def _pipes_fit_the_hole(self) -> Config:
        hole = self.well.hole_diameter
        total = sum(s.length for s in self.sections)
        for i, section in enumerate(self.sections):
            if section.outer_diameter >= hole:
                raise ValueError(
                    f"sections[{i}].outer_diameter {section.outer_diameter} m does not fit the hole_diameter {hole} m"
                )
            for j, stab in enumerate(section.stabilisers):
                if stab.diameter >= hole:
                    raise ValueError(f"sections[{i}].stabilisers[{j}].diameter {stab.diameter} m does not fit the hole")
                if stab.diameter < section.outer_diameter:
                    raise ValueError(f"sections[{i}].stabilisers[{j}].diameter is smaller than the pipe")
                if stab.distance_from_bit > total:
                    raise ValueError(f"sections[{i}].stabilisers[{j}].distance_from_bit is beyond the string length")
        if 2.0 * self.bit.radius > hole * 1.0001:
            raise ValueError(f"bit.radius {self.bit.radius} m is larger than the hole radius")
        return self

    @model_validator(mode="after")
    def _simulable(self) -> Config:
        """A time step and mesh this machine can run: the refusal says what they would cost."""
        elements = self.element_count
        step = step_time_estimate(min(elements, 10**12))
        if elements > MAX_ELEMENTS:
            memory_gib = (MEMORY_MIB_BASE + MEMORY_KIB_PER_ELEMENT * elements / 1024) / 1024
            raise ValueError(
                f"mesh.max_element_length: {self.mesh.max_element_length:g} m gives {elements} elements, more than "
                f"the {MAX_ELEMENTS} allowed: about {memory_gib:.3g} GiB of memory, "
                f"{_wall_text(ASSEMBLY_MS_PER_ELEMENT * 1e-3 * elements)} to assemble and {_wall_text(step)} per "
                f"time step ({self.solver.time_step / step:.2g}x real time); lengthen mesh.max_element_length"
            )
        dt = self.solver.time_step
        if dt < MIN_TIME_STEP:
            raise ValueError(
                f"solver.time_step: {dt:g} s is below the {MIN_TIME_STEP:g} s minimum: one simulated second would "
                f"take {1 / dt:.3g} steps, about {_wall_text(step / dt)} of wall time on this {elements}-element "
                f"mesh ({dt / step:.2g}x real time)"
            )
        return self

    @property
    def string_length(self) -> float:
        return math.fsum(s.length for s in self.sections)

    @property
    def element_count(self) -> int:
        """Finite elements of the mesh: each section (and stabiliser split) into pieces <= max_element_length."""
        longest = self.mesh.max_element_length
        breaks = {0.0, self.string_length}
        position = 0.0
        for section in self.sections:
            position += section.length
            breaks.add(position)
            breaks.update(self.string_length - stab.distance_from_bit for stab in section.stabilisers)
        points = sorted(breaks)
        count = 0
        for a, b in zip(points[:-1], points[1:]):
            ratio = (b - a) / longest
            if b - a > 1e-9:
                count += max(1, math.ceil(ratio - 1e-9)) if math.isfinite(ratio) else 10**18
        return count


# ---------------------------------------------------------------------------------------------
# Loading, overriding, dumping


def _format_location(loc: tuple[Any, ...]) -> str:
    text = ""
    for part in loc:
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            text += ("." if text else "") + str(part)
    return text


def one_line(err: ValidationError) -> str:
    """A pydantic error as one line naming the first offending key (shared by every validated input)."""
    first = err.errors()[0]
    where = _format_location(tuple(p for p in first["loc"] if p != "__root__"))
    message = first["msg"]
    if first["type"] == "extra_forbidden":
        message = "unknown key"
    message = message.removeprefix("Value error, ")
    extra = f" (and {len(err.errors()) - 1} more)" if len(err.errors()) > 1 else ""
    return f"{where}: {message}{extra}" if where else f"{message}{extra}"


def from_mapping(data: dict[str, Any] | None, source: str = "config") -> Config:
    """Build a validated :class:`Config` from plain data; raises :class:`ConfigError`."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: the top level must be a mapping of sections, got {type(data).__name__}")
    try:
        return Config.model_validate(data)
    except ValidationError as err:
        raise ConfigError(" ".join(f"{source}: {one_line(err)}".split())) from None  # a key may hold a newline


class _Loader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 scalars: booleans only true/false, ``1e5`` a float."""


_Loader.yaml_implicit_resolvers = {
    first: [(tag, regex) for tag, regex in resolvers if tag != "tag:yaml.org,2002:bool"]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF"))
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float", re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+.0123456789"))  # 1e5, 2.0e6, .5e1: YAML 1.1 wants a signed exponent after a dot, 1.2 does not


def parse_yaml(text: str) -> Any:
    """YAML text as plain data, with the scalar rules of :class:`_Loader` (raises yaml.YAMLError)."""
    return yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader subclass


def _parse_scalar(text: str) -> Any:
    try:
        return parse_yaml(text)
    except (yaml.YAMLError, RecursionError):
        return text


def apply_overrides(data: dict[str, Any], overrides: list[str] | tuple[str, ...]) -> dict[str, Any]:
    """Apply ``section.key=value`` overrides (YAML-parsed values) to plain config data.

    List items are addressed by index: ``sections.0.length=3000``.
    """
    result = copy.deepcopy(data)  # plain data; 100x faster than a YAML round trip (sweeps build thousands)
    for item in overrides:
        if not isinstance(item, str) or "=" not in item:
            raise ConfigError(f"--set {item!r}: expected key=value, e.g. top_drive.inertia=800")
        key, value = item.split("=", 1)
        _set_path(result, key, _parse_scalar(value), item)
    return result


def _set_path(data: dict[str, Any], key: str, value: Any, item: str) -> None:
    """``data[a][b]... = value`` for the dotted ``key`` (``item`` names the override in errors)."""
    parts = key.strip().split(".")
    if not all(parts):
        raise ConfigError(f"--set {item!r}: empty key component")
    node: Any = data
    for depth, part in enumerate(parts[:-1]):
        node = _descend(node, part, parts[: depth + 1], item)
    last = parts[-1]
    if isinstance(node, list):
        node[_index(node, last, item)] = value
    else:
        node[last] = value


def _index(node: list[Any], part: str, item: str) -> int:
    if not part.isdigit() or int(part) >= len(node):
        raise ConfigError(f"--set {item!r}: {part!r} is not an index of a list of {len(node)}")
    return int(part)


def _descend(node: Any, part: str, path: list[str], item: str) -> Any:
    if isinstance(node, list):
        return node[_index(node, part, item)]
    if not isinstance(node, dict):
        raise ConfigError(f"--set {item!r}: {'.'.join(path[:-1])} is not a section")
    if part in node and node[part] is not None and not isinstance(node[part], dict | list):
        raise ConfigError(f"--set {item!r}: {'.'.join(path)} is a value, not a section")
    if part not in node or node[part] is None:
        node[part] = {}
    return node[part]


def _merge(base: dict[str, Any], top: dict[str, Any]) -> dict[str, Any]:
    """``top`` over ``base``, recursing into mappings; lists and scalars of ``top`` replace."""
    merged = dict(base)
    for key, value in top.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = _merge(merged[key], value)
        else:
            merged[key] = value
    return merged


def default_data() -> dict[str, Any]:
    """The built-in defaults as plain data (what `--set` edits when no file is given)."""
    return Config().model_dump(mode="json")


def read_yaml(path: Path, error: type[Exception]) -> Any:
    """A YAML file's data; bad YAML, a binary or unreadable file raise ``error`` with one line naming the file."""
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as err:
        raise error(f"{path}: not a YAML text file (byte {err.start} is not UTF-8)") from None
    except OSError as err:
        raise error(f"{path}: cannot read ({err.strerror or type(err).__name__})") from None
    if "\x00" in text:
        raise error(f"{path}: not a YAML text file (it holds NUL bytes)")
    try:
        return parse_yaml(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise error(f"{path}: not valid YAML{where}") from None
    except RecursionError:
        raise error(f"{path}: not valid YAML (nested too deeply)") from None


def load(path: str | Path | None = None, overrides: list[str] | tuple[str, ...] = ()) -> Config:
    """Load a YAML config file (or the built-in defaults) and apply ``--set`` overrides."""
    source = "config"
    data: dict[str, Any] = {}
    if path is not None:
        path = Path(path)
        source = str(path)
        if not path.is_file():
            raise ConfigError(f"{path}: config file not found")
        loaded = read_yaml(path, ConfigError)
        if loaded is not None and not isinstance(loaded, dict):
            raise ConfigError(f"{path}: the top level must be a mapping of sections")
        data = loaded or {}
    if overrides:
        data = apply_overrides(_merge(default_data(), data), overrides)
        source += " with --set"
    return from_mapping(data, source)


def with_overrides(config: Config, overrides: list[str] | tuple[str, ...] | dict[str, Any]) -> Config:
    """``config`` with ``key=value`` overrides (or a {dotted key: value} mapping) applied and validated.

    Mapping values are used as given (a string is not parsed) and must be plain scalars: a list,
    an array (``ros2 param set key '[1,2]'``) or bytes is refused with :class:`ConfigError`.
    """
    data = config.model_dump(mode="json")
    if isinstance(overrides, dict):
        for key, value in overrides.items():
            if value is not None and not isinstance(value, bool | int | float | str):
                kind = type(value).__name__
                raise ConfigError(f"parameter update: {key}: a {kind} value is not accepted (expected one number)")
            _set_path(data, str(key), value, f"{key}={value!r}")
        return from_mapping(data, "parameter update")
    return from_mapping(apply_overrides(data, list(overrides)), "parameter update")


def flatten(data: Any, empty: str | None = None, prefix: str = "") -> dict[str, Any]:
    """Plain nested data (a config dump) as {dotted key: leaf value}; ``empty``: the value an
    empty list stands as (None: it has no key)."""
    if isinstance(data, dict):
        out: dict[str, Any] = {}
        for key, value in data.items():
            out.update(flatten(value, empty, f"{prefix}{key}."))
        return out
    if isinstance(data, list):
        out = {}
        for index, value in enumerate(data):
            out.update(flatten(value, empty, f"{prefix}{index}."))
        return {prefix[:-1]: empty} if not out and prefix and empty is not None else out
    return {prefix[:-1]: data}


def flat(config: Config) -> dict[str, Any]:
    """Every leaf value by its dotted key (``sections.0.length``), as plain data."""
    return flatten(config.model_dump(mode="json"))


def changed_keys(old: Config, new: Config) -> list[str]:
    """Dotted keys whose values differ between two configs."""
    a, b = flat(old), flat(new)
    return sorted(k for k in a.keys() | b.keys() if a.get(k) != b.get(k))


def dump(config: Config) -> str:
    """The fully resolved config as YAML (recorded with every run)."""
    # libyaml's emitter when PyYAML has it: the same text, 7x faster (every recording starts with it)
    return yaml.dump(config.model_dump(mode="json"), Dumper=getattr(yaml, "CSafeDumper", yaml.SafeDumper), sort_keys=False)


def parameter_table(model: type[BaseModel] = Config, prefix: str = "") -> list[tuple[str, str, str, str, str]]:
    """(key, symbol, unit, default, meaning) for every parameter: the documentation source."""
    rows: list[tuple[str, str, str, str, str]] = []
    for name, field in model.model_fields.items():
        key = f"{prefix}{name}"
        annotation = field.annotation
        if isinstance(annotation, type) and issubclass(annotation, BaseModel):
            rows.extend(parameter_table(annotation, key + "."))
            continue
        extra = field.json_schema_extra if isinstance(field.json_schema_extra, dict) else {}
        if name == "sections":
            rows.extend(parameter_table(PipeSection, "sections[]."))
            rows.extend(parameter_table(Stabiliser, "sections[].stabilisers[]."))
            continue
        if name == "stabilisers":
            continue
        default = field.default
        if isinstance(default, Enum):
            default = default.value
        shown = "required" if field.is_required() else repr(default)
        rows.append((key, str(extra.get("symbol", "")), str(extra.get("unit", "")), shown, field.description or ""))
    return rows
