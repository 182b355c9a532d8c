"""`drill-sim bench`: speed figures of the headless simulator, measured on this machine.

Figures, not assertions (targets live in the README, next to the figures this prints):

* real-time factor (simulated s per wall s) and per-step time of the default config and of the
  same string meshed at about 100, 300, 1000 and 3000 elements, every physics term on;
* where the default rig's step goes: Newton iterations per step, the CPU time of one
  nonlinear force pass (and of its wall contact part) and of one solve
  (:mod:`drill_sim.stepping.profile`);
* the fitted exponent of per-step time against element count (O(n) means 1);
* per-step time over the time of one bare LAPACK band solve (``dpbtrs``) of the same
  node-major matrix (half-bandwidth 11), measured in the same run: how close a whole step is
  to the linear algebra an implicit step cannot avoid;
* ``drill-sim run`` of the default config with recording and with ``--no-record``, in turn
  (three times each, the fastest of each kept: other load on the machine only ever slows a
  run down): both real-time factors, their ratio, the same ratio in CPU time of the run's thread
  (what other load disturbs least), the wall time recording adds per output sample and the
  bag's size;
* time to the first step with a warm and with a cold numba cache (separate processes);
* peak memory (resident set) of this process;
* with ``--node``: the ROS 2 node in ``realtime`` mode beside ``drill-sim echo drill/state``
  and a 100 Hz ``stiff_pi`` controller node (late steps per 10 000, lag p99, catch-up time
  after one injected stall, step times) and in ``fast`` mode with recording against the
  headless simulator (:mod:`drill_sim.ros.bench`);
* with ``--live``: the cost of the live Foxglove server with nobody connected, in a ``fast``
  node and in a headless run (:func:`drill_sim.ros.bench.bench_live`);
* with ``--terms``, instead of all the above: what the physics terms of issue 9 cost, the
  Stribeck wall friction and the Bingham or power-law mud torque and drag, each on its own
  and the first two together, against the rig with them off, at the rig's own drive speed and
  at 9 rad/s (:func:`measure_terms`).

Each case runs from the static equilibrium at 9 rad/s, the drive speed of the regular
stick-slip cycle, for ``--seconds`` simulated seconds after one second of warm-up.
"""

from __future__ import annotations

import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from typing import Any

from drill_sim import machine

import numpy as np
import scipy.linalg
from scipy.linalg import lapack

from drill_sim import config as config_module
from drill_sim.stepping.simulator import Simulator

@dataclass(frozen=True)
class MeshFigure:
    elements: int
    dofs: int
    step_us: float  # wall time per time step [µs]
    real_time_factor: float
    solve_us: float  # one LAPACK dpbtrs of the same size [µs]
    step_over_solve: float
    refactorisations: int


@dataclass(frozen=True)
class RecordingFigure:
    seconds: float  # simulated seconds of each run
    rtf_recording: float  # real-time factor of drill-sim run (its own figure: loop, bag open and close)
    rtf_no_record: float  # the same with --no-record
    ratio: float  # rtf_recording / rtf_no_record (the target: >= 0.85)
    cpu_ratio: float  # the same in CPU seconds of the run's thread (no-record CPU / recording CPU)
    per_sample_us: float  # wall time recording adds per output sample [µs]
    samples: int
    bag_mib: float  # size of the MCAP file [MiB]


def measure_recording(base: config_module.Config, seconds: float, repeats: int = 3) -> RecordingFigure:
    """``drill-sim run`` with and without recording, alternately, from the same initial state."""
    from drill_sim.io.recorder import BagRecorder
    from drill_sim.io.sink import BagSink
    from drill_sim.stepping.run import run_headless

    cfg = config_module.with_overrides(base, ["top_drive.initial_speed_cmd=9.0"])
    best: dict[bool, Any] = {}
    cpu: dict[bool, float] = {}
    size = 0
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeats):
            for record in (False, True):
                sink = None
                if record:
                    recorder = BagRecorder(os.path.join(tmp, f"run{i}.mcap"))
                    recorder.preflight()  # as drill-sim run does, before the simulator is built
                    sink = BagSink(recorder)
                sim = Simulator(cfg)
                started = time.thread_time()
                result = run_headless(sim, seconds, sink=sink, progress=False)
                cpu[record] = min(cpu.get(record, math.inf), time.thread_time() - started)
                if record not in best or result.wall_time < best[record].wall_time:
                    best[record] = result
                if sink is not None:
                    size = os.path.getsize(sink.recorder.paths.mcap)
    with_bag, without = best[True], best[False]
    samples = len(with_bag.samples)
    return RecordingFigure(seconds, with_bag.real_time_factor, without.real_time_factor,
                           with_bag.real_time_factor / without.real_time_factor, cpu[False] / cpu[True],
                           (with_bag.wall_time - without.wall_time) / samples * 1e6, samples, size / 2**20)


def bare_band_solve_us(n_dof: int, repeats: int = 200) -> float:
    """Median time of one dpbtrs (factor given) on an SPD band matrix of half-bandwidth 11."""
    rng = np.random.default_rng(0)
    ab = rng.uniform(-1.0, 1.0, (12, n_dof))
    ab[0] = 30.0
    factor = scipy.linalg.cholesky_banded(ab, lower=True)
    rhs = rng.normal(size=n_dof)
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        lapack.dpbtrs(factor, rhs, lower=1)
        samples.append(time.perf_counter() - start)
    return float(np.median(samples) * 1e6)


def measure_mesh(base: config_module.Config, elements: int | None, seconds: float) -> MeshFigure:
    overrides = ["top_drive.initial_speed_cmd=9.0"]
    if elements is not None:
        overrides.append(f"mesh.max_element_length={base.string_length / elements:.9g}")
    sim = Simulator(config_module.with_overrides(base, overrides))
    sim.advance(1.0)  # compiles nothing new, but settles caches and the first refactorisation
    refactorisations = sim.state.refactorisations
    start = time.perf_counter()
    sim.advance(seconds)
    wall = time.perf_counter() - start
    steps = round(seconds / sim.dt)
    n_el = sim.model.element_length.size
    solve = bare_band_solve_us(sim.model.n_dof)
    step_us = wall / steps * 1e6
    return MeshFigure(n_el, sim.model.n_dof, step_us, seconds / wall, solve, step_us / solve,
                      sim.state.refactorisations - refactorisations)


def measure_step_parts(base: config_module.Config) -> dict[str, Any]:
    """Where the default rig's step goes (:func:`drill_sim.stepping.profile.step_parts`), at 9 rad/s."""
    from drill_sim.stepping.profile import step_parts

    sim = Simulator(config_module.with_overrides(base, ["top_drive.initial_speed_cmd=9.0"]))
    sim.advance(1.0)
    parts = step_parts(sim)
    return {**asdict(parts), "accounted_us": parts.accounted_us}


def startup_seconds(cold: bool, config_path: str | None) -> float:
    """Wall time from interpreter start to the end of the first step, in a fresh process."""
    code = (
        "import time; t0 = time.perf_counter()\n"
        "from drill_sim import config; from drill_sim.stepping.simulator import Simulator\n"
        f"sim = Simulator(config.load({config_path!r}))\n"
        "sim.step(); print(time.perf_counter() - t0)\n"
    )
    env = dict(os.environ)
    with tempfile.TemporaryDirectory() as cache:
        if cold:
            env["NUMBA_CACHE_DIR"] = cache
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


TERM_CASES = (  # (name, overrides that turn the term on); a config's own non-zero setting is kept
    ("terms off", ()),
    ("Stribeck wall", ("contact.stribeck_speed",)),
    ("Bingham mud", ("mud.rheology=bingham",)),
    ("power-law mud", ("mud.rheology=power_law",)),
    ("Stribeck + Bingham", ("contact.stribeck_speed", "mud.rheology=bingham")),
)
TYPICAL_STRIBECK_SPEED = 0.1  # v_s [m/s] where the config has none: the field fit's 0.108, rounded


@dataclass(frozen=True)
class TermFigure:
    case: str
    drive_speed: float  # ω_cmd [rad/s]
    step_us: float  # wall time per time step, fastest of the repeats [µs]
    real_time_factor: float
    iterations_per_step: float  # Newton iterations per step
    refactorisations: int  # factor renewals in the timed window
    relative_rtf: float  # real-time factor over the same drive speed's "terms off" (issue 9: >= 0.9)


def _term_overrides(base: config_module.Config, case: tuple[str, ...]) -> list[str]:
    off = ["contact.stribeck_speed=0", "mud.rheology=none"]
    stribeck = base.contact.stribeck_speed or TYPICAL_STRIBECK_SPEED
    on = [f"contact.stribeck_speed={stribeck:g}" if item == "contact.stribeck_speed" else item for item in case]
    return off + on


def measure_terms(base: config_module.Config, seconds: float, repeats: int = 3) -> list[TermFigure]:
    """Every :data:`TERM_CASES` case, ``repeats`` rounds in turn, the fastest run of each kept.

    Each run starts from the static equilibrium and is timed over ``seconds`` after one second;
    a run is deterministic, so its repeats do the same work and only other load on the machine
    makes one slower. The drive speeds are the config's own initial command and 9 rad/s.
    """
    speeds = sorted({base.top_drive.initial_speed_cmd, 9.0} - {0.0})
    best: dict[tuple[str, float], tuple[float, float, int]] = {}
    for _ in range(repeats):
        for speed in speeds:
            for name, case in TERM_CASES:
                overrides = [*_term_overrides(base, case), f"top_drive.initial_speed_cmd={speed:g}"]
                sim = Simulator(config_module.with_overrides(base, overrides))
                sim.advance(1.0)
                s = sim.state
                iterations, refactorisations, steps = s.newton_iterations, s.refactorisations, s.steps
                start = time.perf_counter()
                sim.advance(seconds)
                wall = time.perf_counter() - start
                steps = s.steps - steps
                figure = (wall / steps * 1e6, (s.newton_iterations - iterations) / steps,
                          s.refactorisations - refactorisations)
                if (name, speed) not in best or figure[0] < best[name, speed][0]:
                    best[name, speed] = figure
    figures = []
    for speed in speeds:
        off_us = best[TERM_CASES[0][0], speed][0]
        for name, _ in TERM_CASES:
            step_us, per_step, renewals = best[name, speed]
            figures.append(TermFigure(name, speed, step_us, 1e6 * base.solver.time_step / step_us, per_step,
                                      renewals, off_us / step_us))
    return figures


def run_terms(config_path: str | None, seconds: float) -> dict[str, Any]:
    base = config_module.load(config_path)
    return {"machine": machine.describe(), "config": config_path or "built-in defaults", "seconds": seconds,
            "terms": [asdict(f) for f in measure_terms(base, seconds)]}


def report_terms(figures: dict) -> str:
    lines = [
        f"machine        {figures['machine']}",
        f"config         {figures['config']}, {figures['seconds']:g} s per run, fastest of 3",
        "",
        "ω_cmd rad/s  case                  µs/step     RTF  Newton/step  refactorisations  RTF vs off",
    ]
    for t in figures["terms"]:
        lines.append(f"{t['drive_speed']:11.3g}  {t['case']:<20} {t['step_us']:8.0f} {t['real_time_factor']:7.2f} "
                     f"{t['iterations_per_step']:12.2f} {t['refactorisations']:17d} {100 * t['relative_rtf']:10.0f} %")
    return "\n".join(lines)


def fitted_exponent(figures: list[MeshFigure]) -> float:
    x = np.log([f.elements for f in figures])
    y = np.log([f.step_us for f in figures])
    return float(np.polyfit(x, y, 1)[0])


def run(config_path: str | None, seconds: float, counts: tuple[int, ...], node_realtime_s: float | None = None,
        node_fast_s: float = 20.0, live_s: float | None = None, realtime_priority: int = 0) -> dict[str, Any]:
    base = config_module.load(config_path)
    startup_seconds(False, config_path)  # make sure the cache is warm before timing it
    figures: dict[str, Any] = {
        "machine": machine.describe(),
        "config": config_path or "built-in defaults",
        "time_step_s": base.solver.time_step,
        "default": asdict(measure_mesh(base, None, seconds)),
        "step_parts": measure_step_parts(base),
        "meshes": [asdict(measure_mesh(base, n, seconds)) for n in counts],
        "recording": asdict(measure_recording(base, seconds)),
        "startup_warm_s": startup_seconds(False, config_path),
        "startup_cold_s": startup_seconds(True, config_path),
    }
    # the exponent needs two meshes at least (`--elements` with no counts skips the study)
    figures["exponent"] = fitted_exponent([MeshFigure(**m) for m in figures["meshes"]]) if len(counts) >= 2 else None
    figures["peak_memory_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    if node_realtime_s is not None:
        from drill_sim.ros import bench as node_bench

        figures["node"] = node_bench.run(node_realtime_s, node_fast_s, config_path, realtime_priority)
    if live_s is not None:
        from drill_sim.ros import bench as node_bench

        figures["live"] = node_bench.bench_live(live_s, config_path)
    return figures


def report(figures: dict) -> str:
    d = figures["default"]
    lines = [
        f"machine        {figures['machine']}",
        f"config         {figures['config']}, Δt = {figures['time_step_s'] * 1e3:g} ms",
        f"default        {d['elements']} elements, {d['dofs']} dofs: {d['step_us']:.0f} µs/step, "
        f"RTF {d['real_time_factor']:.2f}, {d['step_over_solve']:.2f}x one band solve ({d['solve_us']:.0f} µs)",
        f"step parts     {figures['step_parts']['iterations_per_step']:.2f} Newton iterations per step; one force "
        f"pass {figures['step_parts']['force_us']:.0f} µs (wall contact {figures['step_parts']['wall_contact_us']:.0f}), "
        f"one solve {figures['step_parts']['solve_us']:.0f} µs: {figures['step_parts']['accounted_us']:.0f} of "
        f"{figures['step_parts']['step_us']:.0f} µs CPU per step",
        "",
        "elements   dofs   µs/step     RTF   dpbtrs µs   step/solve   refactorisations",
    ]
    for m in figures["meshes"]:
        lines.append(f"{m['elements']:8d} {m['dofs']:6d} {m['step_us']:9.0f} {m['real_time_factor']:7.2f} "
                     f"{m['solve_us']:11.0f} {m['step_over_solve']:12.2f} {m['refactorisations']:18d}")
    r = figures["recording"]
    lines += [
        "",
        f"recording      drill-sim run, {r['seconds']:g} s: RTF {r['rtf_recording']:.2f} recording, "
        f"{r['rtf_no_record']:.2f} with --no-record ({100 * r['ratio']:.0f} %, in CPU time {100 * r['cpu_ratio']:.0f} %); "
        f"{r['per_sample_us']:.0f} µs per sample ({r['samples']} samples, {r['bag_mib']:.1f} MiB)",
        (f"exponent of step time vs elements: {figures['exponent']:.2f}" if figures["exponent"] is not None
         else "exponent of step time vs elements: not measured (fewer than two element counts)"),
        f"start-up to first step: warm cache {figures['startup_warm_s']:.2f} s, cold cache {figures['startup_cold_s']:.1f} s",
        f"peak memory: {figures['peak_memory_mib']:.0f} MiB",
    ]
    if figures.get("node"):
        from drill_sim.ros import bench as node_bench

        lines += ["", *node_bench.report(figures["node"])]
    if figures.get("live"):
        from drill_sim.ros import bench as node_bench

        lines += ["", *node_bench.report_live(figures["live"])]
    return "\n".join(lines)
