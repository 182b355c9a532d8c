"""The machine a benchmark ran on, in one line (every ``drill-sim bench`` report starts with it)."""

from __future__ import annotations

import os
import sys
from pathlib import Path


def describe() -> str:
    """CPU model, core count and Python version, e.g. ``Intel(R) Xeon(R) ..., 2 cores, Python 3.11.7``."""
    cpu = "unknown cpu"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {sys.version.split()[0]}"


__all__ = ["describe"]
