"""The step profile of drill-sim bench: its iteration count is the integrator's, its parts are real passes."""

from __future__ import annotations

import math

from rigs import SHORT

from drill_sim import config
from drill_sim.stepping.profile import step_parts
from drill_sim.stepping.simulator import FAST_ITERATIONS, Simulator


def _sim() -> Simulator:
    sim = Simulator(config.load(None, [*SHORT, "top_drive.initial_speed_cmd=9.0"]))
    sim.advance(0.2)
    return sim


def test_fast_and_slow_paths_count_the_same_iterations() -> None:
    batched, single = _sim(), _sim()
    before = batched.state.newton_iterations
    assert before == single.state.newton_iterations and before >= round(0.2 / batched.dt)  # at least one per step
    batched.advance(0.1)
    for _ in range(round(0.1 / single.dt)):
        single.step()  # the slow path, step by step: the same iterations on the same states
    assert batched.state.newton_iterations == single.state.newton_iterations
    assert batched.state.newton_iterations - before >= round(0.1 / batched.dt)


def test_step_parts_measure_the_steps_they_take() -> None:
    sim = _sim()
    steps_before, time_before = sim.state.steps, sim.time
    parts = step_parts(sim, steps=200, repeats=500)
    assert parts.steps == 200 == sim.state.steps - steps_before
    assert math.isclose(sim.time, time_before + 200 * sim.dt)
    assert 1.0 <= parts.iterations_per_step <= FAST_ITERATIONS
    assert 0.0 < parts.wall_contact_us < parts.force_us and parts.solve_us > 0.0 and parts.step_us > 0.0
    assert parts.accounted_us >= parts.iterations_per_step * parts.force_us
