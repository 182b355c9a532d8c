"""The numba band kernels against LAPACK (their slow, clear twin) and a dense solve."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from drill_sim import config
from drill_sim.linalg import _kernels as kern
from drill_sim.linalg import banded
from drill_sim.stepping.simulator import Simulator


def random_spd_band(n: int, bw: int, seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    ab = rng.uniform(-1.0, 1.0, (bw + 1, n))
    ab[0] = 2.0 * (bw + 1) + rng.uniform(0.0, 1.0, n)  # diagonally dominant: SPD
    return ab


@pytest.mark.parametrize("bw", [3, 4, 11])
def test_band_cholesky_and_solve_match_lapack(bw: int) -> None:
    ab = random_spd_band(200, bw)
    rows = np.empty((200, bw + 1))
    assert kern.band_cholesky(ab, rows)
    rhs = np.random.default_rng(2).normal(size=200)
    x = rhs.copy()
    kern.band_cholesky_solve(rows, x)
    np.testing.assert_allclose(x, banded.reference_solve(ab, rhs), rtol=1e-12, atol=1e-14)
    lapack = np.empty_like(rows)
    kern.band_rows_from_lapack(scipy.linalg.cholesky_banded(ab, lower=True), lapack)
    np.testing.assert_allclose(lapack, rows, rtol=1e-12)


def test_node_block_products_match_dense_for_every_linear_matrix() -> None:
    model = Simulator(config.load(None, ["sections.0.length=200"])).model
    x = np.random.default_rng(3).normal(size=model.n_dof)
    for ab in (model.mass, model.stiffness, model.damping):
        out = np.zeros(model.n_dof)
        kern.block_matvec_add(*banded.to_blocks(ab), x, 2.0, out)
        expected = 2.0 * banded.to_dense(ab) @ x
        np.testing.assert_allclose(out, expected, rtol=0, atol=1e-12 * np.abs(expected).max())


def test_node_blocks_refuse_a_matrix_outside_the_pattern() -> None:
    ab = banded.empty_band(12)
    ab[0] = 1.0
    ab[1, 0] = 0.5  # couples u and v of node 0
    with pytest.raises(ValueError, match="outside the node-block pattern"):
        banded.to_blocks(ab)


@pytest.mark.parametrize("bw", [3, 4])
def test_cholesky_refuses_an_indefinite_matrix(bw: int) -> None:
    ab = random_spd_band(20, bw)
    ab[0, 7] = -50.0
    assert not kern.band_cholesky(ab, np.empty((20, bw + 1)))


def test_decoupled_solve_of_the_effective_matrix_equals_the_dense_node_major_solve() -> None:
    cfg = config.load(None, ["sections=[{length: 100, outer_diameter: 0.127, inner_diameter: 0.076}]"])
    sim = Simulator(cfg)
    level = sim._level(0)
    m = sim.model
    dense = banded.to_dense(level.scheme.c0 * m.mass + (1 + sim.alpha) * (m.stiffness + level.scheme.c1 * m.damping))
    dense[np.diag_indices_from(dense)] += level.diagonal
    w, tx = np.arange(m.n_nodes) * 6 + 2, np.arange(m.n_nodes) * 6 + 3
    assert np.count_nonzero(level.roll_coupling) > 0  # the string starts held by the wall
    dense[w, tx] += level.roll_coupling
    dense[tx, w] += level.roll_coupling
    free = ~m.fixed
    rhs = np.random.default_rng(4).normal(size=m.n_dof) * free
    x = rhs.copy()
    kern.decoupled_solve(level.rows, sim._position, x, np.zeros(m.n_dof))
    expected = np.zeros(m.n_dof)
    expected[free] = np.linalg.solve(dense[np.ix_(free, free)], rhs[free])
    np.testing.assert_allclose(x, expected, rtol=1e-9, atol=1e-18)


def test_interleaved_decoupled_solve_equals_the_plain_band_solve_in_that_order() -> None:
    sim = Simulator(config.load(None, ["sections.0.length=100"]))
    level, position = sim._level(0), sim._position
    rhs = np.random.default_rng(5).normal(size=sim.model.n_dof)
    gathered = np.empty_like(rhs)
    gathered[position] = rhs
    kern.band_cholesky_solve(level.rows, gathered)
    x = rhs.copy()
    kern.decoupled_solve(level.rows, position, x, np.zeros_like(x))
    np.testing.assert_array_equal(x, gathered[position])


def test_decoupling_refuses_a_matrix_that_couples_dof_kinds() -> None:
    ab = banded.empty_band(12)
    ab[0] = 1.0
    ab[1, 0] = 0.5  # couples u and v of node 0
    with pytest.raises(ValueError, match="couples"):
        banded.to_decoupled(ab, banded.decoupled_order(2))


def test_interleaved_decoupled_cholesky_equals_the_plain_band_cholesky_to_the_bit() -> None:
    sim = Simulator(config.load(None, ["sections.0.length=100"]))
    level = sim._level(0)
    matrix = level.base_matrix.copy()
    matrix[0] += np.random.default_rng(6).uniform(0.0, 1e6, matrix.shape[1])
    plain, interleaved = np.empty((matrix.shape[1], 5)), np.empty((matrix.shape[1], 5))
    assert kern.band_cholesky(matrix, plain) and kern.decoupled_cholesky(matrix, interleaved)
    np.testing.assert_array_equal(interleaved, plain)
    matrix[0, sim._position[6 * 4 + 2]] = -1.0  # a w on the diagonal made negative: not SPD
    assert not kern.decoupled_cholesky(matrix, interleaved)
