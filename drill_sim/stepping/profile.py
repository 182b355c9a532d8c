"""Where a time step's CPU time goes: Newton iterations per step, one force pass, one solve.

A step of :func:`~drill_sim.stepping._kernels.advance_steps` is a modified-Newton loop: every
iteration evaluates the nonlinear force (:func:`~drill_sim.physics._kernels.nonlinear_force`:
elements, wall contact and friction, bit, drive, mud) and, unless the residual has converged,
solves with the pre-factorised effective matrix
(:func:`~drill_sim.linalg._kernels.decoupled_solve`); a converged step therefore costs
``iterations`` force passes and ``iterations - 1`` solves, plus the linear products of the
predictor. :func:`step_parts` measures each part on the simulator's current state, in numba
loops of their own (no Python call per repetition), and the iterations over real steps, so
``drill-sim bench`` can say what bounds the step, measured rather than guessed.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from drill_sim._jit import kernel
from drill_sim.linalg._kernels import decoupled_solve
from drill_sim.physics._kernels import nonlinear_force, wall_forces

from .simulator import Simulator


@dataclass(frozen=True)
class StepParts:
    steps: int  # steps taken to count the iterations
    iterations_per_step: float  # mean modified-Newton iterations (force passes) per step
    force_us: float  # one nonlinear force pass [µs CPU]
    wall_contact_us: float  # of which wall contact and friction at every contact point [µs CPU]
    solve_us: float  # one solve with the factor [µs CPU]
    step_us: float  # CPU time per step of advance_steps on the same state [µs]

    @property
    def accounted_us(self) -> float:
        """What the iterations explain: force passes and solves (the rest is products and copies)."""
        return self.iterations_per_step * self.force_us + max(self.iterations_per_step - 1.0, 0.0) * self.solve_us


@kernel
def _repeat_force(n, q, v, dt, string, params, cmd, committed, surface, trial):
    for _ in range(n):
        nonlinear_force(q, v, dt, string, params, cmd, committed, surface, trial)


@kernel
def _repeat_wall(n, q, v, string, contact, committed, trial):
    for _ in range(n):
        wall_forces(q, v, string, contact, committed, trial)


@kernel
def _repeat_solve(n, rows, position, b, work):
    for _ in range(n):
        b[:] = 1.0  # the same right-hand side each time: a solve's cost does not depend on it
        decoupled_solve(rows, position, b, work)


def _cpu_us(run: object, repeats: int) -> float:
    start = time.process_time()
    run()  # type: ignore[operator]
    return (time.process_time() - start) / repeats * 1e6


def step_parts(sim: Simulator, steps: int = 1000, repeats: int = 2000) -> StepParts:
    """Measure on ``sim``, which it advances by ``steps`` steps (its iterations are counted on them)."""
    s = sim.state
    first_steps, first_iterations = s.steps, s.newton_iterations
    start = time.process_time()
    sim.advance(steps * sim.dt)
    step_us = (time.process_time() - start) / (s.steps - first_steps) * 1e6
    iterations = (s.newton_iterations - first_iterations) / (s.steps - first_steps)
    level = sim._level(0)
    if level.rows is None:  # the last batch ended on a renewal that failed: the next step refactorises
        sim._factorise(level, s.kernel_state, s.commands)
    factor = sim._factor(level)
    q, v = s.q.copy(), s.v.copy()
    trial, state = sim._trial, s.kernel_state
    args = (q, v, sim.dt, sim.string, sim.params, s.commands, state, s.surface, trial)
    _repeat_force(1, *args)
    force = _cpu_us(lambda: _repeat_force(repeats, *args), repeats)
    wall_args = (q, v, sim.string, sim.params.contact, state, trial)
    _repeat_wall(1, *wall_args)
    wall = _cpu_us(lambda: _repeat_wall(repeats, *wall_args), repeats)
    b, work = np.empty_like(q), np.empty_like(q)
    _repeat_solve(1, factor.rows, factor.position, b, work)
    solve = _cpu_us(lambda: _repeat_solve(repeats, factor.rows, factor.position, b, work), repeats)
    return StepParts(s.steps - first_steps, iterations, force, wall, solve, step_us)
