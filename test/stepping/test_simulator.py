"""Simulator stepping: the fast multi-step path against the step path, failure handling."""

from __future__ import annotations

import numpy as np
import pytest

from drill_sim import config
from drill_sim.stepping.simulator import Simulator


def test_advance_equals_repeated_steps() -> None:
    """The numba multi-step path and the Python step path are the same integrator."""
    cfg = config.load(None, ["sections.0.length=200", "top_drive.initial_speed_cmd=5"])
    fast, slow = Simulator(cfg), Simulator(cfg)
    fast.advance(1.5)
    steps = round(1.5 / cfg.solver.time_step)
    for _ in range(steps):
        slow.step()
    assert fast.state.steps == slow.state.steps == steps
    np.testing.assert_array_equal(fast.state.q, slow.state.q)
    np.testing.assert_array_equal(fast.state.v, slow.state.v)
    np.testing.assert_array_equal(fast.state.bit, slow.state.bit)


def test_a_step_that_fails_even_halved_leaves_the_last_good_state(monkeypatch) -> None:
    from drill_sim.errors import SolverError

    sim = Simulator(config.load(None, ["sections.0.length=200", "top_drive.initial_speed_cmd=5"]))
    sim.advance(0.2)
    before = sim.state.copy()
    attempt = sim._attempt
    calls = []

    def attempt_failing_late(level, max_iter):  # the first half step converges, everything after fails
        calls.append(level.scheme.dt)
        if len(calls) <= 3:
            return (max_iter + 1, 1.0) if len(calls) < 3 else attempt(level, max_iter)
        return max_iter + 1, 1.0

    monkeypatch.setattr(sim, "_attempt", attempt_failing_late)
    with pytest.raises(SolverError, match="did not converge"):
        sim.step()
    assert sim.state.steps == before.steps and sim.state.time == before.time
    np.testing.assert_array_equal(sim.state.q, before.q)
    np.testing.assert_array_equal(sim.state.surface.position, before.surface.position)
