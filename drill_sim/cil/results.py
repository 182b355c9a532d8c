"""What a controller-in-the-loop run scored, computed from its recording.

Scores, over ``[start, end]`` of the run (the scenario's ``score_from`` excludes the start-up):

* ``stick_slip_severity`` = (max − min) / (2 mean) of the bit speed [-];
* ``stick_time``: time with |bit speed| < the recorded ``output.stick_speed`` [s];
* ``mean_rop`` [m/h]; ``peak_surface_torque``: largest |surface torque| [kN·m];
* ``energy`` = ∫ T_motor · ω_td dt, the work the top drive put in [MJ] (trapezoidal rule on the
  ``drill/state`` samples).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from drill_sim.tables import format_table
from drill_sim.units import M_H_PER_M_S

SCORE_KEYS = ("stick_slip_severity", "stick_time", "mean_rop", "peak_surface_torque", "energy")
SCORE_UNITS = {"stick_slip_severity": "-", "stick_time": "s", "mean_rop": "m/h", "peak_surface_torque": "kN·m",
               "energy": "MJ"}


@dataclass
class CilResult:
    """One controller on one scenario; each score is also an attribute (``result.stick_time``)."""

    controller: str
    scenario: str
    bag: Path
    duration: float  # simulated s actually run
    scores: dict[str, float]
    failure: str | None = None  # "controller exited with code 1 at t = ..." / "controller silent since t = ..."
    watchdog: list[str] = field(default_factory=list)  # diagnostics watchdog states seen after a failure
    log: str = ""

    def __getattr__(self, name: str) -> Any:
        scores = self.__dict__.get("scores", {})
        if name in scores:
            return scores[name]
        raise AttributeError(name)


def score_recording(bag: Path, start: float, namespace: str = "/") -> dict[str, float]:
    """The :data:`SCORE_KEYS` of the recording at ``bag`` over ``[start, end]``, in the units of :data:`SCORE_UNITS`.

    ``namespace``: the rig's, whose ``drill/state`` the bag holds under ``<namespace>/drill/state``.
    """
    from drill_sim.analysis import metrics
    from drill_sim.analysis.rundata import from_bag
    from drill_sim.io.reader import read_bag

    run = from_bag(bag)
    keep = run.time >= start - 1e-9
    t, speed = run.time[keep], run.bit_speed[keep]
    from drill_sim.io.topics import qualify

    name = qualify("drill/state", namespace).strip("/")
    state = read_bag(bag, [name])[name]
    sel = state.time >= start - 1e-9
    ts = state.time[sel]
    power = state["motor_torque"][sel] * state["top_drive_speed"][sel]
    energy = float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(ts))) if ts.size > 1 else math.nan
    return {
        "stick_slip_severity": metrics.severity(speed),
        "stick_time": metrics.stick_time(t, speed, run.threshold),
        "mean_rop": float(np.nanmean(run.rop[keep])) * M_H_PER_M_S,
        "peak_surface_torque": float(np.nanmax(np.abs(run.surface_torque[keep]))) / 1e3,
        "energy": energy / 1e6,
    }


def format_results(results: list[CilResult]) -> str:
    """Scores side by side (first column: the first result, e.g. the baseline), then any failures."""
    header = ["score", *[r.controller for r in results]]
    rows = [[f"{key} [{SCORE_UNITS[key]}]", *[f"{r.scores[key]:.4g}" for r in results]] for key in SCORE_KEYS]
    lines = [format_table(header, rows, right=tuple(range(1, len(header))))]
    lines += [f"{r.controller}: {r.failure}; watchdog: {r.watchdog[-1] if r.watchdog else 'not reported'}"
              for r in results if r.failure]
    return "\n".join(lines)
