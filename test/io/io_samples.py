"""The io tests' child recorder (io_child_writer.py): how far it gets before it is stopped."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from rigs import make_outputs

from drill_sim.io import read_bag

HERE = Path(__file__).resolve().parent
FLUSHED = 200  # samples io_child_writer.py writes and flushes before it says READY


def run_until_ready(out: Path, mode: str) -> subprocess.Popen[str]:
    """Start io_child_writer.py recording to ``out``; return once it has flushed FLUSHED samples."""
    proc = subprocess.Popen(
        [sys.executable, str(HERE / "io_child_writer.py"), str(out), mode],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    assert proc.stdout is not None
    line = proc.stdout.readline()  # blocks until the child has flushed FLUSHED samples
    assert line.strip() == f"READY {FLUSHED}", proc.stderr.read() if proc.stderr else line
    time.sleep(0.3)  # let it write (and flush) some more
    return proc


def check_prefix(out: Path, minimum: int) -> int:
    """The recording at ``out`` holds samples 0, 1, ... (at least ``minimum``); returns their count."""
    state = read_bag(out)["drill/state"]
    n = len(state)
    assert n >= minimum
    np.testing.assert_array_equal(state["wob"], [make_outputs(i).wob for i in range(n)])
    return n
