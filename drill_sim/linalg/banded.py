"""The band-storage convention, stated once.

Global matrices are symmetric with half-bandwidth ``BANDWIDTH`` (two 6-DOF nodes per element,
node-major DOF numbering, so an element touches 12 consecutive DOFs). They are stored in
LAPACK's *lower* symmetric band form, the form of ``scipy.linalg.cholesky_banded(lower=True)``
and ``pbtrf``/``pbtrs``:

    ab[i - j, j] = A[i, j]   for j <= i <= min(n - 1, j + BANDWIDTH)

so ``ab`` has shape ``(BANDWIDTH + 1, n)`` and row 0 is the diagonal. Everything that builds,
factorises or multiplies a band matrix goes through this module or the numba kernels that
follow the same layout.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

BANDWIDTH = 11


def empty_band(n_dof: int) -> np.ndarray:
    return np.zeros((BANDWIDTH + 1, n_dof))


def assemble(blocks: np.ndarray, n_dof: int) -> np.ndarray:
    """Band matrix of symmetric 12x12 element blocks, element e on DOFs 6e .. 6e+11 (vectorised)."""
    ab = empty_band(n_dof)
    n_el = blocks.shape[0]
    for j in range(12):
        for i in range(j, 12):
            ab[i - j, j : j + 6 * n_el : 6] += blocks[:, i, j]
    return ab


def add_diagonal(ab: np.ndarray, dof: int, value: float) -> None:
    ab[0, dof] += value


def to_dense(ab: np.ndarray) -> np.ndarray:
    """The full symmetric matrix (for tests and modal analysis of small models)."""
    bands, n = ab.shape
    dense = np.zeros((n, n))
    for k in range(bands):
        idx = np.arange(n - k)
        dense[idx + k, idx] = ab[k, : n - k]
        dense[idx, idx + k] = ab[k, : n - k]
    return dense


def to_sparse(ab: np.ndarray):
    """The symmetric matrix as scipy CSC (for eigen-solvers)."""
    import scipy.sparse

    bands, n = ab.shape
    offsets, diagonals = [], []
    for k in range(bands):
        diagonals.append(ab[k, : n - k])
        offsets.append(-k)
        if k:
            diagonals.append(ab[k, : n - k])
            offsets.append(k)
    return scipy.sparse.diags(diagonals, offsets, shape=(n, n), format="csc")


def pinned(ab: np.ndarray, fixed: np.ndarray) -> np.ndarray:
    """A copy of ``ab`` with the rows and columns of the ``fixed`` DOFs replaced by the identity."""
    out = ab.copy()
    bands = out.shape[0]
    for i in np.flatnonzero(fixed):
        out[:, i] = 0.0
        for k in range(1, bands):
            if i - k >= 0:
                out[k, i - k] = 0.0
        out[0, i] = 1.0
    return out


def to_general_band(ab: np.ndarray) -> np.ndarray:
    """Lower symmetric band → LAPACK general band (l = u = bandwidth), the form of ``solve_banded``."""
    bw = ab.shape[0] - 1
    n = ab.shape[1]
    full = np.zeros((2 * bw + 1, n))
    for k in range(bw + 1):
        full[bw + k, : n - k] = ab[k, : n - k]  # sub-diagonals
        full[bw - k, k:] = ab[k, : n - k]  # super-diagonals
    return full


def reference_solve(ab: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """LAPACK pbtrf + pbtrs through scipy: the slow, clear twin of the numba band solver."""
    factor = scipy.linalg.cholesky_banded(ab, lower=True)
    return scipy.linalg.cho_solve_banded((factor, True), rhs)


# ---------------------------------------------------------------------------------------------
# Decoupled order. The linear matrices (M, K, C and so the effective matrix) never couple
# axial, torsional and the two bending planes; only the nonlinear forces do, and they live in
# the residual, except one coupling the tangent keeps: a wall contact that holds the pipe
# (stuck, or sliding slowly) ties the node's twist θx to its lateral motion along the wall,
# k R_c t (physics._kernels.tangent_diagonal). A string lying on the low side of a horizontal
# hole has its wall tangent t along z, so torsion is numbered with the x-z plane:
#
#     [u_0..u_N-1 | v_0, θz_0, v_1, θz_1, ... | θx_0, w_0, θy_0, θx_1, w_1, θy_1, ...]
#
# The matrices then have half-bandwidth 4 instead of 11, so a solve or product costs about a
# third. (Axial, torsion and both planes apart, half-bandwidth 3, was 20 % cheaper per solve
# but the modified Newton iteration then missed the rolling coupling and took 25 % more
# iterations per step: measured on the default rig at 3 and 9 rad/s.) The kernels keep
# node-major vectors and permute only inside the linear algebra.

DECOUPLED_BANDWIDTH = 4


def decoupled_order(n_nodes: int) -> np.ndarray:
    """position[node-major dof] = index in the decoupled order."""
    n = n_nodes
    node = np.arange(n)
    position = np.empty(6 * n, dtype=np.int64)
    position[0::6] = node  # u
    position[1::6] = n + 2 * node  # v
    position[5::6] = n + 2 * node + 1  # θz
    position[3::6] = 3 * n + 3 * node  # θx
    position[2::6] = 3 * n + 3 * node + 1  # w
    position[4::6] = 3 * n + 3 * node + 2  # θy
    return position


def decoupled_chain(position: np.ndarray) -> np.ndarray:
    """Chain of each decoupled position: 0 axial, 1 the x-y plane, 2 torsion with the x-z plane."""
    n = position.size // 6
    return np.searchsorted(np.array([n, 3 * n]), np.arange(position.size), side="right")


def to_decoupled(ab: np.ndarray, position: np.ndarray) -> np.ndarray:
    """A node-major lower band matrix in the decoupled order, as a lower band of width 4.

    Raises ValueError if the matrix couples DOFs of two chains (then the decoupled solve would
    be wrong) or reaches beyond the band.
    """
    bands, n = ab.shape
    chain = decoupled_chain(position)
    out = np.zeros((DECOUPLED_BANDWIDTH + 1, n))
    for k in range(bands):
        for j in range(n - k):
            value = ab[k, j]
            if value == 0.0:
                continue
            a, b = position[j + k], position[j]
            lo, hi = min(a, b), max(a, b)
            if hi - lo > DECOUPLED_BANDWIDTH or chain[lo] != chain[hi]:
                raise ValueError(f"matrix couples dofs {j} and {j + k} across DOF kinds")
            out[hi - lo, lo] += value
    return out


# ---------------------------------------------------------------------------------------------
# Node blocks, for products. Within a node and between neighbours the linear matrices only
# couple a DOF with its own kind: u-u, θx-θx, (v, θz) among themselves, (w, θy) among
# themselves. NODE_PAIRS lists those (row, col) DOF pairs of a node's diagonal block (upper
# triangle) and NEIGHBOUR_PAIRS those of the block coupling node i (rows) to node i+1 (cols).

NODE_PAIRS = ((0, 0), (3, 3), (1, 1), (1, 5), (5, 5), (2, 2), (2, 4), (4, 4))
NEIGHBOUR_PAIRS = ((0, 0), (3, 3), (1, 1), (1, 5), (5, 1), (5, 5), (2, 2), (2, 4), (4, 2), (4, 4))


def to_blocks(ab: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A node-major lower band matrix as (diagonal blocks (n, 8), neighbour blocks (n-1, 10)).

    Raises ValueError if an entry falls outside the two patterns (the products would drop it).
    """
    bands, n_dof = ab.shape
    n = n_dof // 6
    covered = np.zeros_like(ab, dtype=bool)

    def gather(pairs: tuple[tuple[int, int], ...], offset: int, nodes: int) -> np.ndarray:
        """Entry (6k + r, 6k + offset + c) of every node k < nodes, for each pair (r, c): (nodes, pairs)."""
        out = np.zeros((nodes, len(pairs)))
        base = 6 * np.arange(nodes)
        for k, (r, c) in enumerate(pairs):
            distance = abs(offset + c - r)  # the same band row for every node
            if distance < bands:
                lo = base + min(r, offset + c)
                covered[distance, lo] = True
                out[:, k] = ab[distance, lo]
        return out

    diagonal = gather(NODE_PAIRS, 0, n)
    neighbour = gather(NEIGHBOUR_PAIRS, 6, max(n - 1, 0))
    if np.any(ab[~covered] != 0.0):
        raise ValueError("matrix couples dofs outside the node-block pattern")
    return diagonal, neighbour
