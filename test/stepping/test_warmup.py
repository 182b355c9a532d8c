"""warm_up: every kernel signature a rig uses is in memory afterwards; compiling is announced once, when it starts."""

from __future__ import annotations

import subprocess
import sys

import numba
import pytest

from drill_sim.stepping.warmup import COMPILING, compile_watch

#: In a fresh interpreter: the kernel signatures after warm_up, then after building and running the
#: default rig (and config/default.yaml) in every way sim_node and drill-sim run do.
_CHILD = """
import sys
from numba.core.registry import CPUDispatcher
from drill_sim import config
from drill_sim.stepping.simulator import Simulator
from drill_sim.stepping.warmup import exercise, warm_up

def signatures():
    return {(name, attr, sig) for name, mod in list(sys.modules.items()) if name.startswith("drill_sim.")
            for attr, obj in vars(mod).items() if isinstance(obj, CPUDispatcher) for sig in obj.signatures}

warm_up()
before = signatures()
for cfg in (config.load(None), config.load(sys.argv[1])):
    sim = Simulator(cfg)
    exercise(sim)
    sim.advance(0.2)
    sim.reset()
    sim.step()
missing = sorted(map(str, signatures() - before))
print("MISSING", missing)
"""


@pytest.mark.slow
def test_after_warm_up_the_default_rig_needs_no_new_kernel() -> None:
    from rigs import ROOT

    proc = subprocess.run([sys.executable, "-c", _CHILD, str(ROOT / "config" / "default.yaml")],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "MISSING []", proc.stdout


def test_compiling_is_announced_once_as_it_starts_and_never_on_a_warm_call() -> None:
    @numba.njit  # no cache: compiles on the first call in every process
    def twice(x: float) -> float:
        return 2.0 * x

    said: list[str] = []
    with compile_watch(said.append) as first:
        assert twice(2.0) == 4.0
        assert twice(3) == 6.0  # a second signature: compiled too, announced no more
    assert said == [COMPILING]
    assert first.compiled == []  # only drill_sim's kernels are listed, not a test's function
    with compile_watch(said.append) as again:
        twice(5.0)
    assert said == [COMPILING] and again.compiled == []
    assert "nothing to compile" in again.describe()
