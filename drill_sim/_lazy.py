"""Lazy package attributes: ``import drill_sim`` stays cheap, ``drill_sim.Simulator`` imports on first use.

Importing the simulator pulls in numba, scipy and the kernels (seconds); a package whose
``__init__`` imported everything would make every ``import drill_sim.x`` pay for it. A package
instead declares ``{attribute: module}`` once and gets a module ``__getattr__`` (PEP 562) that
imports the module when the attribute is first read, plus a ``__dir__`` that lists them.
Type checkers read the same names from the package's ``if TYPE_CHECKING:`` imports.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping
from typing import Any


def lazy_exports(package: str, sources: Mapping[str, str]) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``__getattr__`` and ``__dir__`` for ``package``: attribute ``name`` comes from ``sources[name]``.

    A source is a module (``.stepping.simulator``: the attribute of the same name) or
    ``module:attribute`` for a name the package exports under another name. A module name
    starting with ``.`` is relative to ``package``. The first read of an attribute stores it
    in the package, so later reads are plain attribute look-ups.
    """

    def __getattr__(name: str) -> Any:
        try:
            module, _, attribute = sources[name].partition(":")
        except KeyError:
            raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        value = getattr(importlib.import_module(module, package), attribute or name)
        setattr(sys.modules[package], name, value)
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(sys.modules[package])) | set(sources))

    return __getattr__, __dir__
