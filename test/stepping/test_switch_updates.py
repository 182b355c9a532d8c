"""The factor's rank-one updates for wall contacts that switch stick/slip (stepping._kernels.update_for_switches).

They change only how fast a step converges, never what it converges to: the updated solve is
checked against the dense solve of S + Σ δ c cᵀ, and a step taken with updates against the same
step without them.
"""

from __future__ import annotations

import numpy as np
import pytest

from drill_sim import config
from drill_sim.linalg import banded
from drill_sim.physics import bundles as pb
from drill_sim.stepping import _kernels as kern
from drill_sim.stepping.simulator import UPDATE_CAPACITY, Simulator

# a short string in stick-slip on the wall: the Stribeck friction keeps contacts switching
STICKING = ["sections.0.length=200", "contact.stribeck_speed=0.1", "top_drive.initial_speed_cmd=3.0"]


def _factor_copy(factor: kern.Factor) -> kern.Factor:
    return factor._replace(rows=factor.rows.copy(), diagonal=factor.diagonal.copy(),
                           roll_coupling=factor.roll_coupling.copy(), point_tangent=factor.point_tangent.copy(),
                           updates=kern.FactorUpdates(*(field.copy() for field in factor.updates)))


def _dense_effective_matrix(sim: Simulator) -> np.ndarray:
    level, m = sim._level(0), sim.model
    assert level.diagonal is not None and level.roll_coupling is not None
    dense = banded.to_dense(level.scheme.c0 * m.mass + (1 + sim.alpha) * (m.stiffness + level.scheme.c1 * m.damping))
    dense[np.diag_indices_from(dense)] += level.diagonal
    w, tx = np.arange(m.n_nodes) * 6 + 2, np.arange(m.n_nodes) * 6 + 3
    dense[w, tx] += level.roll_coupling
    dense[tx, w] += level.roll_coupling
    return dense


def test_the_updated_solve_is_the_dense_solve_of_the_updated_matrix() -> None:
    sim = Simulator(config.load(None, ["sections.0.length=100"]))
    level = sim._level(0)
    factor = sim._factor(level)
    state = sim.state.kernel_state
    held = np.flatnonzero(state.wall_stuck.astype(bool) & (state.normal > 0))
    assert held.size >= 3  # the string starts held by the wall
    trial = pb.copy_state(state)
    trial.wall_stuck[held[:3]] = 0  # three contacts break loose: their friction stiffness drops
    kern.update_for_switches(level.scheme, factor, sim.string, trial, np.zeros(sim.model.n_dof))
    updates = factor.updates
    assert updates.used[0] == 3 and np.all(updates.delta[:3] < 0)
    dense = _dense_effective_matrix(sim)
    for j in range(3):
        u = np.zeros(sim.model.n_dof)
        u[6 * updates.node[j] + np.array([1, 2, 3])] = updates.shape[j]
        dense += updates.delta[j] * np.outer(u, u)
    free = ~sim.model.fixed
    rhs = np.random.default_rng(7).normal(size=sim.model.n_dof) * free
    x = rhs.copy()
    kern.solve_updated(factor, x, np.zeros(sim.model.n_dof))
    expected = np.zeros(sim.model.n_dof)
    expected[free] = np.linalg.solve(dense[np.ix_(free, free)], rhs[free])
    np.testing.assert_allclose(x, expected, rtol=1e-8, atol=1e-12 * np.abs(expected).max())


def test_steps_converge_to_the_same_state_with_or_without_updates() -> None:
    sim = Simulator(config.load(None, STICKING))
    sim.advance(1.0)
    updated_steps = 0
    for _ in range(400):
        level, s = sim._level(0), sim.state
        results = []
        for scheme in (level.scheme, level.scheme._replace(switch_updates=False, renew_at=0)):
            factor = _factor_copy(sim._factor(level))
            before = factor.updates.used[0]
            commands = s.commands.copy()
            kern.apply_hook_rate_limit(scheme, sim.params, commands, s.kernel_state)
            iterations, _, _ = kern.hht_step(scheme, 30, factor, sim.matrices, sim.string, sim.params, commands,
                                             s.kernel_state, s.surface, sim._trial, sim._work)
            assert iterations <= 30
            results.append((sim._trial.q.copy(), sim._trial.g.copy(), factor.updates.used[0] != before))
        (q_with, g_with, updated), (q_without, g_without, _) = results
        updated_steps += updated
        # both within the residual tolerance of the same nonlinear step: their difference is that small
        scale = np.abs(q_without).max()
        np.testing.assert_allclose(q_with, q_without, rtol=0, atol=1e-6 * scale)
        np.testing.assert_allclose(g_with, g_without, rtol=0, atol=1e-4 * sim.force_scale)
        sim.step()
    assert updated_steps >= 20  # the comparison covered steps that made updates


def test_full_updates_renew_the_factor_at_the_next_step() -> None:
    sim = Simulator(config.load(None, STICKING))
    sim.advance(0.5)
    level = sim._level(0)
    assert level.updates is not None
    level.updates.used[0] = UPDATE_CAPACITY
    renewals = sim.state.refactorisations
    sim.step()
    assert sim.state.refactorisations == renewals + 1
    assert level.updates.used[0] < UPDATE_CAPACITY


def test_reset_restores_the_factor_with_its_updates() -> None:
    """A run after reset() is bit-identical to the first: the updates made on the way are undone too."""
    sim = Simulator(config.load(None, STICKING))
    sim.advance(1.0)
    first = sim.state.q.copy()
    assert sim.state.refactorisations < round(1.0 / sim.dt)  # steps reused the factor, so updates were carried
    sim.reset()
    sim.advance(1.0)
    np.testing.assert_array_equal(sim.state.q, first)


@pytest.mark.parametrize("updates", [True, False])
def test_the_retry_after_a_failed_step_makes_no_updates(updates: bool) -> None:
    """The slow path's second try (plain modified Newton on a fresh factor) keeps that factor as it is."""
    sim = Simulator(config.load(None, STICKING))
    sim.advance(0.5)
    level = sim._level(0)
    scheme = level.scheme._replace(renew_at=0, switch_updates=updates)
    factor = _factor_copy(sim._factor(level))
    factor.updates.used[0] = 0
    factor.updates.stuck[:] = 1 - sim.state.kernel_state.wall_stuck  # every contact looks switched
    s = sim.state
    kern.hht_step(scheme, 30, factor, sim.matrices, sim.string, sim.params, s.commands.copy(), s.kernel_state,
                  s.surface, sim._trial, sim._work)
    assert (factor.updates.used[0] > 0) == updates
