"""Compile (or load from numba's cache) every simulator kernel before anything is timed.

numba compiles a kernel on its first call and keeps the machine code in its cache (beside the
installed package, or under ``$NUMBA_CACHE_DIR``: :data:`drill_sim._jit.CACHE_DIR`, keyed on
the kernels' sources): after a fresh install the first simulator
step waits some 30 s for the compiler; a later process only loads the code. :func:`warm_up`
makes that happen at a chosen moment, on a tiny rig that reaches every kernel the simulator
calls (the statics, a factorisation, a single step with its hook-load rate limit and commit,
a batch of fast steps, in speed and in torque drive):

* ``drill-sim warmup`` (the README's install command runs it): compile once, at install time;
* ``sim_node``, before its realtime clock can start: a first start after an install is then
  not taken for a rig falling behind real time;
* ``drill-sim run``, before its timer starts: the run's real-time factor is the simulator's;
* a sweep's client, before its workers start: they load the cache instead of all compiling.

Compilation is announced when it starts: ``on_compile(message)`` is called once, at the first
kernel numba has to compile rather than load (numba's ``numba:compile`` event fires only on a
cache miss), so a log says "compiling" exactly when that is the case, never on a warm start.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from numba.core import event

from drill_sim.config import Config, from_mapping

if TYPE_CHECKING:
    from drill_sim.stepping.simulator import Simulator

#: What a log says while kernels compile (the caller may prefix its name).
COMPILING = ("compiling the numba kernels (once after an install, about half a minute; "
             "`drill-sim warmup` does it ahead of time)")

#: The rig of the warm-up: 100 m of pipe in four elements, every physics term at its default.
_TINY = {"sections": [{"length": 100.0, "outer_diameter": 0.127, "inner_diameter": 0.076}],
         "mesh": {"max_element_length": 25.0}}


@dataclass
class WarmUp:
    """What :func:`warm_up` did."""

    seconds: float = 0.0  # wall time [s]
    compiled: list[str] = field(default_factory=list)  # drill_sim kernels numba compiled (not in its cache), in order
    cache: str = ""  # where numba keeps the compiled code (the first compiled kernel's cache directory)

    def describe(self) -> str:
        if not self.compiled:
            return f"numba kernels loaded from the cache in {self.seconds:.1f} s (nothing to compile)"
        return (f"numba kernels ready in {self.seconds:.1f} s: {len(self.compiled)} compiled and cached"
                + (f" in {self.cache}" if self.cache else ""))


class _CompileListener(event.Listener):
    """Records every kernel numba compiles; calls ``on_first`` as the first one starts."""

    def __init__(self, result: WarmUp, on_first: Callable[[str], object] | None) -> None:
        self.result = result
        self.on_first = on_first
        self.announced = False

    def on_start(self, ev: event.Event) -> None:
        dispatcher = (ev.data or {}).get("dispatcher")
        function = getattr(dispatcher, "py_func", None)
        if not self.announced and self.on_first is not None:
            self.on_first(COMPILING)
        self.announced = True
        if not getattr(function, "__module__", "").startswith("drill_sim."):
            return  # numba's own overloads (np.empty, str, ...), compiled along with a kernel
        if not self.result.cache:
            self.result.cache = str(getattr(getattr(dispatcher, "stats", None), "cache_path", "") or "")
        self.result.compiled.append(getattr(function, "__qualname__", "?"))

    def on_end(self, ev: event.Event) -> None:
        pass


@contextmanager
def compile_watch(on_first: Callable[[str], object] | None = None) -> Iterator[WarmUp]:
    """Within the block, record the kernels numba compiles (and announce the first, as :func:`warm_up`)."""
    result = WarmUp()
    start = time.perf_counter()
    with event.install_listener("numba:compile", _CompileListener(result, on_first)):
        yield result
    result.seconds = time.perf_counter() - start


def exercise(sim: Simulator) -> None:
    """Call every kernel entry point of ``sim`` once: a step, a batch, torque drive, a hook-load change."""
    sim.step()  # factorisation, hook-load rate limit, one HHT step, commit
    sim.advance(5 * sim.dt)  # a batch of fast steps
    hook_load = sim.outputs().hook_load  # the one in force: valid for this rig
    sim.set_torque_command(0.0)  # within any torque limit
    sim.step()
    sim.advance(5 * sim.dt)
    sim.set_hook_load_command(hook_load)
    sim.step()
    sim.outputs()


def warm_up(config: Config | None = None, on_compile: Callable[[str], object] | None = None) -> WarmUp:
    """Compile or load every kernel in this process, on the tiny rig (and on ``config`` if given).

    ``on_compile(message)`` is called once if anything has to be compiled, as it starts.
    """
    from drill_sim.stepping.simulator import Simulator

    with compile_watch(on_compile) as result:
        exercise(Simulator(from_mapping(_TINY, "warm-up")))
        if config is not None:
            exercise(Simulator(config))
    return result
