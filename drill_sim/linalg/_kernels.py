"""Numba kernels of the band linear algebra: Cholesky factor and solve, node-block products.

The storage conventions are stated once in :mod:`drill_sim.linalg.banded`. The kernels use two
layouts derived from the LAPACK lower band ``ab[i-j, j]``: the *row* layout of a Cholesky factor
``row[i, m] = L[i, i-bw+m]`` (m = bw is the diagonal) for solves, whose diagonal slot holds
1/L_ii (divisions are the slowest part of a thin-band solve), so the inner loops run on
contiguous memory; and (diagonal, neighbour) node blocks (``banded.to_blocks``) for products.
Each has a scipy/LAPACK twin in :mod:`drill_sim.linalg.banded` that the tests hold it to.
"""

from __future__ import annotations

import math

from drill_sim._jit import inline_kernel, kernel



@kernel
def band_rows_from_lapack(factor, out):
    """LAPACK lower band factor (pbtrf) → row layout used by :func:`band_cholesky_solve`."""
    bands, n = factor.shape
    bw = bands - 1
    for i in range(n):
        for m in range(bands):
            j = i - bw + m
            out[i, m] = factor[bw - m, j] if j >= 0 else 0.0
        out[i, bw] = 1.0 / out[i, bw]


@kernel
def band_cholesky(ab, out):
    """Cholesky factor L (A = L Lᵀ) of a LAPACK lower band matrix into the row layout.

    Returns False if A is not positive definite. Half-bandwidth 4, the decoupled order's, has its
    own unrolled loop (:func:`_cholesky_bandwidth_4`): the time stepper renews that factor often.
    """
    bands, n = ab.shape
    if bands == 5:
        return _cholesky_bandwidth_4(ab, out)
    bw = bands - 1
    for i in range(n):
        for m in range(bands):
            j = i - bw + m
            out[i, m] = ab[bw - m, j] if j >= 0 else 0.0
    for i in range(n):
        for m in range(bands):
            j = i - bw + m
            if j < 0:
                continue
            # L[i, j] = (A[i, j] - Σ_k L[i, k] L[j, k]) / L[j, j], k from max(i, j) - bw to j - 1
            s = out[i, m]
            for k in range(max(0, i - bw), j):
                s -= out[i, k - i + bw] * out[j, k - j + bw]
            if m == bw:
                if s <= 0.0:
                    return False
                out[i, m] = math.sqrt(s)
            else:
                out[i, m] = s / out[j, bw]
    for i in range(n):
        out[i, bw] = 1.0 / out[i, bw]
    return True


@kernel
def _cholesky_bandwidth_4(ab, out):
    """:func:`band_cholesky` for half-bandwidth 4, row by row with :func:`_cholesky_row_4`."""
    for i in range(ab.shape[1]):
        if not _cholesky_row_4(ab, out, i, 0):
            return False
    return True


@inline_kernel
def _cholesky_row_4(ab, out, i, start):
    """Row i of a half-bandwidth-4 Cholesky factor, its chain beginning at row ``start``. False if not SPD.

    l_k = (A[i, j] - Σ_{m<k} l_m L[j, i-4+m]) / L[j, j], j = i-4+k ≥ start, k = 0..3, then
    L_ii = sqrt(A_ii - Σ l_k²), the row's four neighbours kept in registers; the row layout keeps
    1/L_ii, so no division is repeated.
    """
    l0 = l1 = l2 = l3 = 0.0
    if i - 4 >= start:
        l0 = ab[4, i - 4] * out[i - 4, 4]
    if i - 3 >= start:
        r = out[i - 3]
        l1 = (ab[3, i - 3] - l0 * r[3]) * r[4]
    if i - 2 >= start:
        r = out[i - 2]
        l2 = (ab[2, i - 2] - l0 * r[2] - l1 * r[3]) * r[4]
    if i - 1 >= start:
        r = out[i - 1]
        l3 = (ab[1, i - 1] - l0 * r[1] - l1 * r[2] - l2 * r[3]) * r[4]
    d = ab[0, i] - l0 * l0 - l1 * l1 - l2 * l2 - l3 * l3
    out[i, 0], out[i, 1], out[i, 2], out[i, 3] = l0, l1, l2, l3
    if not d > 0.0:
        return False
    out[i, 4] = 1.0 / math.sqrt(d)
    return True


@kernel
def decoupled_cholesky(ab, out):
    """:func:`band_cholesky` of a matrix in the decoupled order (banded.decoupled_order), the
    three chains factorised node by node together, as :func:`decoupled_solve` solves them.

    Equal to :func:`band_cholesky` to the bit (the entries between chains are zero in both); the
    interleaving only overlaps the chains' square roots and divisions in the processor.
    """
    n = ab.shape[1] // 6
    for i in range(n):
        ok = _cholesky_row_4(ab, out, i, 0)
        ok &= _cholesky_row_4(ab, out, n + 2 * i, n)
        ok &= _cholesky_row_4(ab, out, n + 2 * i + 1, n)
        ok &= _cholesky_row_4(ab, out, 3 * n + 3 * i, 3 * n)
        ok &= _cholesky_row_4(ab, out, 3 * n + 3 * i + 1, 3 * n)
        ok &= _cholesky_row_4(ab, out, 3 * n + 3 * i + 2, 3 * n)
        if not ok:
            return False
    return True


@kernel
def band_cholesky_solve(rows, b):
    """Solve L Lᵀ x = b in place, L in row layout (the work of LAPACK pbtrs)."""
    n, bands = rows.shape
    bw = bands - 1
    for i in range(n):
        s = b[i]
        lo = max(0, bw - i)
        for m in range(lo, bw):
            s -= rows[i, m] * b[i - bw + m]
        b[i] = s * rows[i, bw]
    for i in range(n - 1, -1, -1):
        x = b[i] * rows[i, bw]
        b[i] = x
        lo = max(0, bw - i)
        for m in range(lo, bw):
            b[i - bw + m] -= rows[i, m] * x


@kernel
def block_matvec_add(diagonal, neighbour, x, scale, out):
    """out += scale · A x with A as node blocks (see banded.to_blocks: NODE_PAIRS, NEIGHBOUR_PAIRS).

    About five multiplications per DOF and no permutation: the cheapest exact product of the
    linear matrices.
    """
    n = diagonal.shape[0]
    for i in range(n):
        o = 6 * i
        d = diagonal[i]
        u, vy, w, tx, ty, tz = x[o], x[o + 1], x[o + 2], x[o + 3], x[o + 4], x[o + 5]
        out[o] += scale * d[0] * u
        out[o + 3] += scale * d[1] * tx
        out[o + 1] += scale * (d[2] * vy + d[3] * tz)
        out[o + 5] += scale * (d[3] * vy + d[4] * tz)
        out[o + 2] += scale * (d[5] * w + d[6] * ty)
        out[o + 4] += scale * (d[6] * w + d[7] * ty)
        if i + 1 < n:
            e = neighbour[i]
            p = o + 6
            u2, vy2, w2, tx2, ty2, tz2 = x[p], x[p + 1], x[p + 2], x[p + 3], x[p + 4], x[p + 5]
            # rows of node i, columns of node i+1
            out[o] += scale * e[0] * u2
            out[o + 3] += scale * e[1] * tx2
            out[o + 1] += scale * (e[2] * vy2 + e[3] * tz2)
            out[o + 5] += scale * (e[4] * vy2 + e[5] * tz2)
            out[o + 2] += scale * (e[6] * w2 + e[7] * ty2)
            out[o + 4] += scale * (e[8] * w2 + e[9] * ty2)
            # the transpose: rows of node i+1, columns of node i
            out[p] += scale * e[0] * u
            out[p + 3] += scale * e[1] * tx
            out[p + 1] += scale * (e[2] * vy + e[4] * tz)
            out[p + 5] += scale * (e[3] * vy + e[5] * tz)
            out[p + 2] += scale * (e[6] * w + e[8] * ty)
            out[p + 4] += scale * (e[7] * w + e[9] * ty)


@kernel
def _forward_row(rows, work, r):
    work[r] = (work[r] - rows[r, 0] * work[r - 4] - rows[r, 1] * work[r - 3] - rows[r, 2] * work[r - 2]
               - rows[r, 3] * work[r - 1]) * rows[r, 4]


@kernel
def _backward_row(rows, work, r):
    x = work[r] * rows[r, 4]
    work[r] = x
    work[r - 1] -= rows[r, 3] * x
    work[r - 2] -= rows[r, 2] * x
    work[r - 3] -= rows[r, 1] * x
    work[r - 4] -= rows[r, 0] * x


@kernel
def decoupled_solve(rows, position, b, work):
    """Solve S x = b in place for S factorised in the decoupled order with half-bandwidth 4.

    Same result as gathering b into that order and calling :func:`band_cholesky_solve`, but the
    three independent chains (axial; the x-y bending plane; torsion with the x-z plane,
    banded.decoupled_order) advance node by node together, so their dependency chains overlap
    in the processor instead of running one after another; the factor entries that would cross
    between chains are zero, which makes the row updates safe.
    """
    n_dof = b.size
    n = n_dof // 6
    for i in range(n_dof):
        work[position[i]] = b[i]
    for r in range(min(4, n)):  # the first rows of the axial chain have no predecessors
        s = work[r]
        for m in range(4 - r, 4):
            s -= rows[r, m] * work[r - 4 + m]
        work[r] = s * rows[r, 4]
    for i in range(n):
        if i >= 4:
            _forward_row(rows, work, i)
        _forward_row(rows, work, n + 2 * i)
        _forward_row(rows, work, n + 2 * i + 1)
        _forward_row(rows, work, 3 * n + 3 * i)
        _forward_row(rows, work, 3 * n + 3 * i + 1)
        _forward_row(rows, work, 3 * n + 3 * i + 2)
    for i in range(n - 1, -1, -1):
        _backward_row(rows, work, 3 * n + 3 * i + 2)
        _backward_row(rows, work, 3 * n + 3 * i + 1)
        _backward_row(rows, work, 3 * n + 3 * i)
        _backward_row(rows, work, n + 2 * i + 1)
        _backward_row(rows, work, n + 2 * i)
        if i >= 4:
            _backward_row(rows, work, i)
    for r in range(min(4, n) - 1, -1, -1):
        x = work[r] * rows[r, 4]
        work[r] = x
        for m in range(4 - r, 4):
            work[r - 4 + m] -= rows[r, m] * x
    for i in range(n_dof):
        b[i] = work[position[i]]


@kernel
def with_diagonal(base, position, diagonal):
    """A copy of ``base`` (decoupled order) plus diag(diagonal) (node-major)."""
    matrix = base.copy()
    for i in range(base.shape[1]):
        matrix[0, position[i]] += diagonal[i]
    return matrix


@kernel
def factorise_pinned(matrix, fixed_decoupled, factor):
    """factor ← Cholesky of ``matrix`` (decoupled order) with the rows and columns of fixed DOFs
    replaced by the identity (in place on ``matrix``). False if not SPD."""
    bands, n = matrix.shape
    for i in range(n):
        if fixed_decoupled[i]:
            for k in range(bands):
                matrix[k, i] = 0.0
                if k > 0 and i - k >= 0:
                    matrix[k, i - k] = 0.0
            matrix[0, i] = 1.0
    return decoupled_cholesky(matrix, factor)
