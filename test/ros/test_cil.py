"""Controllers in the loop: sim_node (lockstep) + a controller process + the cil harness (drill_sim.ros.cil).

The stick-slip scenario is the default rig with a 1.5 km string at 3 rad/s
(config/scenarios/stick_slip.yaml); the numbers measured here are quoted in the README.
"""

from __future__ import annotations

import math
import multiprocessing
import random
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from rigs import ROOT

from drill_sim.cil.results import CilResult
from drill_sim.io.reader import read_bag
from drill_sim.ros.cil import run

pytestmark = [pytest.mark.ros, pytest.mark.slow]
STICK_SLIP = ROOT / "config" / "scenarios" / "stick_slip.yaml"
EXTERNAL = Path(__file__).with_name("external_speed_controller.py")


def _in_parallel(*jobs: tuple[str, Path, float | None]) -> list[CilResult]:
    """``run(controller, STICK_SLIP, out=..., duration=...)`` for each job, each in a process of its own.

    A lockstep run keeps about one core busy between its sim_node, controller and harness, so
    runs side by side take the suite's time down without changing a result (lockstep is
    deterministic); each gets a ROS domain of its own so their topics cannot meet.
    """
    first = random.SystemRandom().randint(1, 200 - len(jobs))
    with ProcessPoolExecutor(max_workers=len(jobs), mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = [pool.submit(run, controller, STICK_SLIP, out=out, duration=duration, domain=first + k)
                   for k, (controller, out, duration) in enumerate(jobs)]
        return [f.result() for f in futures]


@pytest.fixture(scope="module")
def stick_slip_runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cil")
    names = ("stiff_pi", "soft_torque", "ztorque")
    return dict(zip(names, _in_parallel(*((name, tmp / name, None) for name in names)), strict=True))


def test_stiff_pi_stick_slips_and_soft_torque_and_ztorque_reduce_it(stick_slip_runs) -> None:
    stiff, soft, z = (stick_slip_runs[n] for n in ("stiff_pi", "soft_torque", "ztorque"))
    for r in (stiff, soft, z):
        assert r.failure is None, r.failure
        assert r.duration == pytest.approx(30.0)
    print({n: r.scores for n, r in stick_slip_runs.items()})
    assert stiff.stick_slip_severity > 1.0  # the bit sticks and slips to over twice the drive speed
    assert stiff.stick_time > 1.0
    assert soft.stick_slip_severity < 0.7 * stiff.stick_slip_severity
    assert z.stick_slip_severity < 0.8 * stiff.stick_slip_severity
    assert soft.stick_time < 0.2 * stiff.stick_time  # SoftTorque removes the sticking
    assert z.stick_time < 0.6 * stiff.stick_time


def test_identical_runs_give_identical_scores(tmp_path) -> None:
    first, second = _in_parallel(("ztorque", tmp_path / "a", 6.0), ("ztorque", tmp_path / "b", 6.0))
    assert first.failure is None and second.failure is None
    assert first.scores == second.scores
    assert all(math.isfinite(v) for v in first.scores.values()), first.scores
    a = read_bag(first.bag, ["drill/state"])["drill/state"]
    b = read_bag(second.bag, ["drill/state"])["drill/state"]
    assert np.array_equal(a["bit_speed"], b["bit_speed"]) and a["bit_speed"].size == 601


def _controller(*params: str) -> list[str]:
    args = [sys.executable, "-m", "drill_sim.ros.controller_node", "--ros-args", "-p", "controller:=stiff_pi",
            "-p", "speed_setpoint:=3.0", "-p", "set:=['sections.0.length=1200']"]
    for p in params:
        args += ["-p", p]
    return args


def _speed_cmd_after(bag: Path, t0: float) -> tuple[float, float]:
    state = read_bag(bag, ["drill/state"])["drill/state"]
    t, cmd = state.time, state["top_drive_speed_cmd"]
    return float(cmd[np.searchsorted(t, t0)]), float(cmd[-1])


def test_a_crashing_controller_is_reported_and_the_watchdog_shows_in_the_bag(tmp_path) -> None:
    r = run(_controller("fail_at:=2.0"), STICK_SLIP, duration=6.0, out=tmp_path / "crash", after_failure=2.0)
    assert r.failure is not None and r.failure.startswith("controller exited with code 1 at t = 2.0"), r.failure
    assert r.duration == pytest.approx(4.0, abs=0.011)
    assert any("TRIPPED (ramp_down)" in w for w in r.watchdog), r.watchdog
    at_trip, end = _speed_cmd_after(r.bag, 2.6)
    assert end < at_trip - 0.5  # ramp_down at 1 rad/s² for ~1.4 s


def test_a_silent_controller_is_reported_and_the_watchdog_shows_in_the_bag(tmp_path) -> None:
    r = run(_controller("silent_at:=2.0"), STICK_SLIP, duration=6.0, out=tmp_path / "silent", silence=2.0,
            after_failure=2.0)
    assert r.failure is not None and r.failure.startswith("controller silent since t = 2.0"), r.failure
    assert any("TRIPPED" in w for w in r.watchdog), r.watchdog
    at_trip, end = _speed_cmd_after(r.bag, 2.6)
    assert end < at_trip - 0.5


def test_an_external_controller_given_as_a_command_line_works(cil_run) -> None:
    """Through the ``cil_run`` fixture of the drill_sim pytest plugin, as a user's CI would."""
    r = cil_run(f"{sys.executable} {EXTERNAL} 4.0", STICK_SLIP, duration=4.0)
    assert r.failure is None, r.failure + r.log
    assert r.duration == pytest.approx(4.0)
    state = read_bag(r.bag, ["drill/state"])["drill/state"]
    assert state["top_drive_speed_cmd"][-1] == 4.0
    assert math.isfinite(r.stick_slip_severity)


def test_a_namespaced_rig_runs_and_scores(tmp_path) -> None:
    r = run("stiff_pi", STICK_SLIP, duration=2.0, out=tmp_path / "ns", namespace="/rig7")
    assert r.failure is None, r.log
    assert math.isfinite(r.scores["stick_slip_severity"]) and r.duration >= 2.0 - 1e-9
    from rosbags.highlevel import AnyReader

    with AnyReader([r.bag]) as reader:
        assert {c.topic for c in reader.connections} >= {"/rig7/drill/state", "/rig7/top_drive/torque_cmd"}
