"""A recording survives its process being stopped: SIGTERM closes it, SIGKILL is recoverable."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from io_samples import make_outputs

from drill_sim.io import BagError, read_bag, read_config, recover

HERE = Path(__file__).resolve().parent
FLUSHED = 200  # io_child_writer.FLUSHED


def _run_until_ready(out: Path, mode: str) -> subprocess.Popen[str]:
    proc = subprocess.Popen(
        [sys.executable, str(HERE / "io_child_writer.py"), str(out), mode],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    assert proc.stdout is not None
    line = proc.stdout.readline()  # blocks until the child has flushed FLUSHED samples
    assert line.strip() == f"READY {FLUSHED}", proc.stderr.read() if proc.stderr else line
    time.sleep(0.3)  # let it write (and flush) some more
    return proc


def _check_prefix(out: Path, minimum: int) -> int:
    state = read_bag(out)["drill/state"]
    n = len(state)
    assert n >= minimum
    np.testing.assert_array_equal(state["wob"], [make_outputs(i).wob for i in range(n)])
    return n


def test_sigterm_closes_the_bag(tmp_path: Path) -> None:
    out = tmp_path / "term.mcap"
    proc = _run_until_ready(out, "term")
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=20) == 128 + signal.SIGTERM
    directory = out.with_suffix("")
    assert (directory / "metadata.yaml").is_file()  # closed cleanly: no recover needed
    n = _check_prefix(out, FLUSHED + 1)
    assert read_config(out) == "mode: term\n"
    assert n > FLUSHED


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="POSIX only")
def test_sigkill_keeps_what_was_flushed(tmp_path: Path) -> None:
    out = tmp_path / "kill.mcap"
    proc = _run_until_ready(out, "kill")
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=20)
    directory = out.with_suffix("")
    assert not (directory / "metadata.yaml").exists()
    with pytest.raises(BagError, match="truncated"):
        read_bag(out)
    res = recover(out)
    assert res.truncated
    n = _check_prefix(out, FLUSHED)
    assert n > FLUSHED  # the 50 ms flushes after READY made it too
    assert read_config(out) == "mode: kill\n"
