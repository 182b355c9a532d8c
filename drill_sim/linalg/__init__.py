"""Linear algebra of the symmetric band matrices the model assembles (the band convention)."""

from __future__ import annotations

from .banded import BANDWIDTH

__all__ = ["BANDWIDTH"]
