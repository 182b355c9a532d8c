"""The scores of a recorded run, and the side-by-side table."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from drill_sim.analysis import metrics
from drill_sim.cil import SCORE_KEYS, CilResult, format_results, score_recording
from drill_sim.units import M_H_PER_M_S


def test_scores_of_the_recorded_run_from_its_samples(recorded) -> None:
    bag, result, cfg = recorded
    s = result.samples
    keep = s.time >= 1.0 - 1e-9
    scores = score_recording(bag, 1.0)
    assert list(scores) == list(SCORE_KEYS)
    assert scores["stick_slip_severity"] == pytest.approx(metrics.severity(s.bit_speed[keep]), rel=1e-12)
    assert scores["stick_time"] == pytest.approx(metrics.stick_time(s.time[keep], s.bit_speed[keep],
                                                                    cfg.output.stick_speed), abs=1e-12)
    assert scores["mean_rop"] == pytest.approx(np.mean(s.rop[keep]) * M_H_PER_M_S, rel=1e-12)
    assert scores["peak_surface_torque"] == pytest.approx(np.max(np.abs(s.surface_torque[keep])) / 1e3, rel=1e-12)
    power = s.motor_torque[keep] * s.top_drive_speed[keep]
    assert scores["energy"] == pytest.approx(np.trapezoid(power, s.time[keep]) / 1e6, rel=1e-12)
    assert scores["energy"] > 0  # the drive did work on the string


def test_results_side_by_side_with_failures_below() -> None:
    scores = dict.fromkeys(SCORE_KEYS, 1.0)
    ok = CilResult("stiff_pi", "s.yaml", Path("a"), 30.0, scores)
    crashed = CilResult("mine", "s.yaml", Path("b"), 4.0, {**scores, "energy": 0.5},
                        failure="controller exited with code 1 at t = 2.000 s", watchdog=["ok", "TRIPPED (ramp_down)"])
    lines = format_results([ok, crashed]).splitlines()
    assert lines[0].split() == ["score", "stiff_pi", "mine"] and set(lines[1]) == {"-", " "}
    assert lines[-2].split() == ["energy", "[MJ]", "1", "0.5"]
    assert lines[-1] == "mine: controller exited with code 1 at t = 2.000 s; watchdog: TRIPPED (ramp_down)"
    assert crashed.energy == 0.5 and math.isfinite(crashed.stick_time)
    with pytest.raises(AttributeError):
        crashed.no_such_score  # noqa: B018
