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

    def attempt_failing_late(level, max_iter, renew=True):  # the first half step converges, everything after fails
        calls.append(level.scheme.dt)
        if len(calls) <= 3:
            return (max_iter + 1, 1.0) if len(calls) < 3 else attempt(level, max_iter, renew)
        return max_iter + 1, 1.0

    monkeypatch.setattr(sim, "_attempt", attempt_failing_late)
    with pytest.raises(SolverError, match="did not converge"):
        sim.step()
    assert sim.state.steps == before.steps and sim.state.time == before.time
    np.testing.assert_array_equal(sim.state.q, before.q)
    np.testing.assert_array_equal(sim.state.surface.position, before.surface.position)


def test_advance_in_small_batches_equals_one_batch(monkeypatch) -> None:
    """Batching (how often a stop request is seen) does not change the result."""
    from drill_sim.stepping import simulator as simulator_module

    cfg = config.load(None, ["sections.0.length=200", "top_drive.initial_speed_cmd=5"])
    whole = Simulator(cfg)
    whole.advance(1.0)
    monkeypatch.setattr(simulator_module, "MAX_BATCH_STEPS", 7)
    batched = Simulator(cfg)
    batched.advance(1.0)
    assert batched._batch_steps <= 7
    np.testing.assert_array_equal(whole.state.q, batched.state.q)
    np.testing.assert_array_equal(whole.state.bit, batched.state.bit)


def test_advance_answers_a_stop_request_between_batches() -> None:
    sim = Simulator(config.load(None, ["sections.0.length=200", "top_drive.initial_speed_cmd=5"]))
    asked = []

    def stop() -> bool:
        asked.append(sim.state.steps)
        return len(asked) > 2

    assert sim.advance(100.0, stop) is False
    assert 0 < sim.state.steps < round(100.0 / sim.dt)
    assert sim.time == sim.state.steps * sim.dt  # stopped at a whole step
    assert sim.advance(0.01) is True
