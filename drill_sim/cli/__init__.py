"""The ``drill-sim`` command (argparse subcommands); ``python -m drill_sim`` runs the same."""

from __future__ import annotations

from .main import main

__all__ = ["main"]
