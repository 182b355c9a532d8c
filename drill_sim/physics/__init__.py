"""The finite-element model of the drillstring and what is computed from it without time stepping.

| module | holds |
| --- | --- |
| :mod:`.sections` | :class:`Section`: a pipe's derived cross-section properties; :func:`top_section` |
| :mod:`.elements` | the 12-DOF Timoshenko element matrices, pure functions of (length, section) |
| :mod:`.model` | :func:`build_model`: the assembled :class:`DrillstringModel` (band storage) |
| :mod:`.statics` | :func:`solve_static`: the resting string, every run's initial state |
| :mod:`.modal` | :func:`modal_analysis`: natural frequencies and critical rotary speeds |
| :mod:`._kernels` | every numba kernel (contact, friction, bit-rock, drive, the implicit step) |

Attributes load on first use (:mod:`drill_sim._lazy`): importing this package compiles nothing.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from drill_sim._lazy import lazy_exports

if TYPE_CHECKING:
    from .modal import End, ModalBoundary, Mode, modal_analysis
    from .model import DOF, N_DOF, DrillstringModel, build_model
    from .sections import Section, section_of, top_section
    from .statics import Equilibrium, solve_static

__all__ = [
    "DOF",
    "N_DOF",
    "DrillstringModel",
    "End",
    "Equilibrium",
    "ModalBoundary",
    "Mode",
    "Section",
    "build_model",
    "modal_analysis",
    "section_of",
    "solve_static",
    "top_section",
]

__getattr__, __dir__ = lazy_exports(__name__, {
    "DOF": ".model",
    "N_DOF": ".model",
    "DrillstringModel": ".model",
    "End": ".modal",
    "Equilibrium": ".statics",
    "ModalBoundary": ".modal",
    "Mode": ".modal",
    "Section": ".sections",
    "build_model": ".model",
    "modal_analysis": ".modal",
    "section_of": ".sections",
    "solve_static": ".statics",
    "top_section": ".sections",
})
