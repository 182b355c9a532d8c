"""``drill-sim bench --sweep``: throughput and overhead of the sweep engine, measured here.

Figures, not assertions (the targets are in the README next to the figures this prints):

* **cases per minute** on a local cluster of 1 and of 2 worker processes, for cases of
  ``scaling_seconds`` (30) simulated seconds of the default rig at 9 rad/s (the drive speed of
  the regular stick-slip cycle, as ``drill-sim bench``), and the **scaling efficiency**
  rate(2) / (2 · rate(1));
* **scheduling overhead per case**: on one worker, for cases of ``overhead_seconds`` (10) s,
  the wall time of the sweep minus the time the worker spent inside the cases, per case, and
  as a fraction of one case's wall time. This is everything the engine adds per case
  (submission, the scheduler's round trip, result transfer; the client's part-file writes
  overlap the next case).

Cluster start-up is not timed, and every worker first runs one tiny case, so that loading
the numba kernels and the imports (a few seconds per worker, once) does not count as
throughput. Each case builds its own simulator and is scored, as in a real sweep.
"""

from __future__ import annotations

import os
import statistics
import time
from typing import Any

from drill_sim import config as config_module
from drill_sim import machine

from .case import OK, Case, run_case
from .runner import client, execute

SPEED = 9.0  # rad/s


def _cases(base: config_module.Config, count: int, seconds: float, first_repeat: int = 0) -> list[Case]:
    data = config_module.with_overrides(base, {"top_drive.initial_speed_cmd": SPEED}).model_dump(mode="json")
    return [Case(index=i, repeat=first_repeat + i, inputs={}, config=data, duration=seconds, score_from=seconds / 3)
            for i in range(count)]


def _warm_workers(c: Any) -> None:
    tiny = _cases(config_module.from_mapping({
        "sections": [{"length": 100.0, "outer_diameter": 0.127, "inner_diameter": 0.076}],
        "mesh": {"max_element_length": 25.0}}), 1, 0.2)[0]
    futures = [c.submit(run_case, tiny, workers=[address], pure=False, key=f"warm-{address}")
               for address in c.scheduler_info()["workers"]]
    c.gather(futures)


def measure(workers: int, cases: list[Case]) -> dict[str, Any]:
    """Run ``cases`` on a fresh local cluster of ``workers`` processes; wall time from first submit."""
    rows: list[dict[str, Any]] = []
    with client(workers) as c:
        _warm_workers(c)
        start = time.perf_counter()
        execute(c, cases, lambda case, row: rows.append(row))
        wall = time.perf_counter() - start
    failed = [r for r in rows if r["status"] != OK]
    if failed:
        raise RuntimeError(f"bench case failed: {failed[0]['error']}")
    inside = [r["wall_time"] for r in rows]
    return {"workers": workers, "cases": len(rows), "simulated_s": cases[0].duration, "wall_s": wall,
            "cases_per_minute": len(rows) / wall * 60.0, "case_wall_mean_s": statistics.fmean(inside),
            "case_wall_sum_s": sum(inside)}


def run(config_path: str | None = None, cases_per_worker: int = 3, scaling_seconds: float = 30.0,
        overhead_seconds: float = 10.0, overhead_cases: int = 6) -> dict[str, Any]:
    base = config_module.load(config_path)
    load_before = os.getloadavg()[0]
    one = measure(1, _cases(base, cases_per_worker, scaling_seconds))
    two = measure(2, _cases(base, 2 * cases_per_worker, scaling_seconds, first_repeat=100))
    overhead = measure(1, _cases(base, overhead_cases, overhead_seconds, first_repeat=200))
    per_case = (overhead["wall_s"] - overhead["case_wall_sum_s"]) / overhead["cases"]
    return {
        "machine": machine.describe(),
        "config": config_path or "built-in defaults",
        "scaling": [one, two],
        "efficiency": two["cases_per_minute"] / (2.0 * one["cases_per_minute"]),
        "overhead": overhead,
        "overhead_per_case_s": per_case,
        "overhead_fraction": per_case / overhead["case_wall_mean_s"],
        "load_average": [load_before, os.getloadavg()[0]],  # other jobs on the machine skew every figure
    }


def report(figures: dict[str, Any]) -> str:
    lines = [f"machine        {figures['machine']}",
             f"config         {figures['config']}, drive at {SPEED:g} rad/s, local cluster (one process per worker)",
             f"load average   {figures['load_average'][0]:.1f} at the start, {figures['load_average'][1]:.1f} at the end "
             f"(above 0: other jobs share the cores and every figure below)",
             "",
             "workers  cases  simulated s/case  wall s/case  cases/min",
             ]
    for run_ in figures["scaling"]:
        lines.append(f"{run_['workers']:7d} {run_['cases']:6d} {run_['simulated_s']:17.0f} "
                     f"{run_['case_wall_mean_s']:12.2f} {run_['cases_per_minute']:10.2f}")
    o = figures["overhead"]
    lines += ["",
              f"scaling efficiency 2 workers: {100.0 * figures['efficiency']:.0f} % (target >= 80 %)",
              f"scheduling overhead: {1e3 * figures['overhead_per_case_s']:.0f} ms per case = "
              f"{100.0 * figures['overhead_fraction']:.1f} % of a {o['simulated_s']:g} s case "
              f"({o['case_wall_mean_s']:.2f} s wall; target < 5 %), {o['cases']} cases on 1 worker"]
    return "\n".join(lines)
