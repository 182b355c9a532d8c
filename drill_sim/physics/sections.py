"""Cross-section properties of a hollow circular pipe, derived once per section.

Everything downstream (element matrices, contact, fluid) reads these derived values, so the
formulas live here only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from drill_sim.config import Config, Material, PipeSection


def cowper_shear_coefficient(outer_diameter: float, inner_diameter: float, poisson: float) -> float:
    """Cowper's (1966) shear coefficient κ of a hollow circular section.

    κ = 6(1+ν)(1+m²)² / ((7+6ν)(1+m²)² + (20+12ν)m²), m = D_i/D_o.
    """
    m2 = (inner_diameter / outer_diameter) ** 2
    return 6.0 * (1.0 + poisson) * (1.0 + m2) ** 2 / (
        (7.0 + 6.0 * poisson) * (1.0 + m2) ** 2 + (20.0 + 12.0 * poisson) * m2
    )


@dataclass(frozen=True)
class Section:
    """A pipe section: geometry, material and the stiffness/inertia values the FE model uses."""

    outer_diameter: float  # D_o [m]
    inner_diameter: float  # D_i [m]
    youngs_modulus: float  # E [Pa]
    poisson_ratio: float  # ν [-]
    density: float  # ρ_s [kg/m³]

    @property
    def area(self) -> float:
        """Steel area A_s [m²]."""
        return math.pi / 4.0 * (self.outer_diameter**2 - self.inner_diameter**2)

    @property
    def outer_area(self) -> float:
        """Area enclosed by the outer surface A_o [m²] (displaces mud)."""
        return math.pi / 4.0 * self.outer_diameter**2

    @property
    def inner_area(self) -> float:
        """Bore area A_i [m²] (holds mud)."""
        return math.pi / 4.0 * self.inner_diameter**2

    @property
    def second_moment(self) -> float:
        """Area moment of inertia I [m⁴]."""
        return math.pi / 64.0 * (self.outer_diameter**4 - self.inner_diameter**4)

    @property
    def polar_moment(self) -> float:
        """Polar moment I_p = 2I [m⁴]."""
        return 2.0 * self.second_moment

    @property
    def shear_modulus(self) -> float:
        """G = E / (2(1+ν)) [Pa]."""
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))

    @property
    def shear_coefficient(self) -> float:
        return cowper_shear_coefficient(self.outer_diameter, self.inner_diameter, self.poisson_ratio)

    @property
    def axial_stiffness(self) -> float:
        """EA [N]."""
        return self.youngs_modulus * self.area

    @property
    def bending_stiffness(self) -> float:
        """EI [N·m²]."""
        return self.youngs_modulus * self.second_moment

    @property
    def torsional_stiffness(self) -> float:
        """GI_p [N·m²]."""
        return self.shear_modulus * self.polar_moment

    @property
    def shear_stiffness(self) -> float:
        """κGA [N]."""
        return self.shear_coefficient * self.shear_modulus * self.area

    @property
    def mass_per_length(self) -> float:
        """ρA [kg/m]."""
        return self.density * self.area

    @property
    def rotary_inertia_per_length(self) -> float:
        """ρI [kg·m]: bending rotary inertia."""
        return self.density * self.second_moment

    @property
    def polar_inertia_per_length(self) -> float:
        """ρI_p [kg·m]: torsional inertia."""
        return self.density * self.polar_moment

    @property
    def torsional_impedance(self) -> float:
        """ζ = I_p sqrt(Gρ) [N·m·s/rad]: characteristic torsional impedance (soft-torque tuning)."""
        return self.polar_moment * math.sqrt(self.shear_modulus * self.density)

    @property
    def torsional_wave_speed(self) -> float:
        """c_t = sqrt(G/ρ) [m/s]."""
        return math.sqrt(self.shear_modulus / self.density)

    @property
    def axial_wave_speed(self) -> float:
        """c_a = sqrt(E/ρ) [m/s]."""
        return math.sqrt(self.youngs_modulus / self.density)


def section_of(pipe: PipeSection, material: Material) -> Section:
    """The properties of one configured pipe section of the given material."""
    return Section(pipe.outer_diameter, pipe.inner_diameter, material.youngs_modulus, material.poisson_ratio,
                   material.density)


def top_section(config: Config) -> Section:
    """The top section (``sections[0]``): the pipe the top drive turns and looks into."""
    return section_of(config.sections[0], config.material)
