"""Buckling loads of the string in the hole: the physical cause behind a solver failure.

A string pushed harder than it can carry laterally buckles; in the model that shows as an
effective matrix that is no longer positive definite or a Newton iteration that stalls. This
module names the cause from the effective tension of the last good state:

* **sinusoidal** (lateral snaking on the low side) of a pipe lying in an inclined hole,
  Dawson & Paslay (1984): F_s = 2 sqrt(E I w sin α / r) [N], with w the buoyed weight per metre
  [N/m], r the radial clearance [m] and α the inclination (90° here: horizontal);
* **helical** (Chen, Lin & Cheatham 1990): F_h = 2√2 sqrt(E I w / r) [N];
* **Euler** of the pipe between two wall contact points of the model, the column load
  π² E I / l² [N] with l the spacing of the contact points (the nodes and the points inside
  long elements, ``contact.point_spacing``): the pipe cannot touch the wall between them, so
  under compression it can buckle "through" the wall there.

Effective tension follows the model's convention (positive in tension; compression negative).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drill_sim.physics.model import DrillstringModel


@dataclass(frozen=True)
class BucklingCheck:
    """The most loaded element against the buckling load that governs it."""

    element: int
    position: float  # element midpoint from the top [m]
    compression: float  # compressive effective force there [N] (> 0 in compression)
    load: float  # the governing buckling load [N]
    mode: str  # which: "sinusoidal", "helical", "Euler of a mesh span", "Euler of the whole string"
    section: str
    longest_stable_span: float  # contact-point spacing whose Euler load carries this compression [m]

    @property
    def buckled(self) -> bool:
        return self.compression > self.load

    def describe(self) -> str:
        advice = (f"set contact.point_spacing below {self.longest_stable_span:.3g} m (the wall holds the pipe "
                  f"only at its contact points)" if "span" in self.mode else "lower the axial load (WOB, hook-side force)")
        return (f"the string buckled: {self.compression / 1e3:.4g} kN of compression at x = {self.position:.4g} m "
                f"({self.section}) exceeds its {self.mode} buckling load {self.load / 1e3:.4g} kN; {advice}")


def check(model: DrillstringModel, axial_force: np.ndarray) -> BucklingCheck:
    """The element whose compression is largest relative to the buckling load that governs it.

    On the wall (buoyed weight w > 0) the lower of the sinusoidal load and the Euler load of the
    element's own span governs, and the helical load once that is passed; without weight the
    pipe is held laterally only at the ends, so the Euler load of the whole string
    (pinned-pinned) governs.
    """
    length = model.element_length
    ei = np.array([model.sections[int(s)].bending_stiffness for s in model.element_section])
    per_metre = model.node_buoyed_weight / np.maximum(model.node_tributary, 1e-12)
    weight = np.maximum(0.5 * (per_metre[:-1] + per_metre[1:]), 0.0)
    clearance = np.maximum(np.minimum(model.node_clearance[:-1], model.node_clearance[1:]), 1e-9)
    compression = -np.asarray(axial_force, dtype=float)
    if not np.any(weight > 0.0):
        load = np.full(length.size, math.pi**2 * ei.min() / model.length**2)
        modes = np.full(length.size, "Euler of the whole string")
    else:
        sinusoidal = 2.0 * np.sqrt(ei * weight / clearance)
        helical = math.sqrt(2.0) * sinusoidal
        points = np.bincount(model.contact_element, minlength=length.size)
        span = math.pi**2 * ei / (length / (points + 1)) ** 2
        load = np.where(span < sinusoidal, span, np.where(compression > helical, helical, sinusoidal))
        modes = np.where(span < sinusoidal, "Euler of a mesh span",
                         np.where(compression > helical, "helical", "sinusoidal"))
    e = int(np.argmax(compression / np.maximum(load, 1e-12)))
    mid = 0.5 * (model.node_x[e] + model.node_x[e + 1])
    section = model.config.sections[int(model.element_section[e])].name
    stable_span = math.pi * math.sqrt(ei[e] / compression[e]) if compression[e] > 0 else math.inf
    return BucklingCheck(e, float(mid), float(compression[e]), float(load[e]), str(modes[e]), section, stable_span)
