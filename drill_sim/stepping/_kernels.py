"""Numba kernels of the time integrator: one HHT-α step, its commit, a batch of steps.

The physics enters only through :func:`drill_sim.physics._kernels.nonlinear_force` and
:func:`~drill_sim.physics._kernels.tangent_diagonal`; the linear algebra through
:mod:`drill_sim.linalg._kernels`. Arguments travel in the bundles below and those of
:mod:`drill_sim.physics.bundles`; :class:`~drill_sim.stepping.simulator.Simulator` builds them.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from drill_sim._jit import kernel
import numpy as np

from drill_sim.linalg._kernels import block_matvec_add, decoupled_solve, factorise_pinned, with_diagonal
from drill_sim.physics._kernels import (add_contact_point_blocks, add_contact_point_product, contact_point_coefficients,
                                       nonlinear_force, surface_at, surface_push, tangent_diagonal)
from drill_sim.physics.bundles import B_PRE_SLOPE, B_ROCK, B_WOB, BIT_RGD, C_HOOK, C_HOOK_TARGET, C_WOB_TARGET
from drill_sim.physics.dofs import N_DOF, TX, W



class Scheme(NamedTuple):
    """HHT-α coefficients for one step size (Hilber, Hughes & Taylor 1977)."""

    dt: float  # step Δt [s]
    alpha: float  # α ∈ [-1/3, 0]: numerical damping of high frequencies (0 = Newmark average acceleration)
    beta: float  # β = (1 - α)² / 4
    gamma: float  # γ = 1/2 - α
    c0: float  # 1 / (β Δt²) [1/s²]
    c1: float  # γ / (β Δt) [1/s]
    tolerance: float  # Newton convergence: max |residual| / force_scale
    force_scale: float  # reference force of the residual norm [N]
    renew_at: int  # the iteration of a step that renews the factor from the iterate's tangent (0: never)


class LinearMatrices(NamedTuple):
    """M, K, C as (diagonal, neighbour) node blocks (banded.to_blocks), for products."""

    mass: tuple
    stiffness: tuple
    damping: tuple


class Factor(NamedTuple):
    """The effective matrix S = c₀M + (1+α)(K + c₁C) + T and its Cholesky factor.

    T, the nonlinear tangent, is a diagonal at the nodes, a (w, θx) entry per node and the
    contact points' element blocks.
    """

    rows: np.ndarray  # factor of S in the decoupled order, row layout (linalg._kernels)
    diagonal: np.ndarray  # T's diagonal at the nodes, node-major
    roll_coupling: np.ndarray  # T's (w, θx) entry of each node (physics._kernels.tangent_diagonal)
    point_tangent: np.ndarray  # T's contact point blocks (physics._kernels.contact_point_coefficients)
    base: np.ndarray  # c₀M + (1+α)(K + c₁C) in decoupled lower band storage (no tangent)
    stiffness_damping: tuple  # K + c₁C as node blocks
    position: np.ndarray  # node-major DOF → decoupled position (banded.decoupled_order)
    fixed_decoupled: np.ndarray  # bool per decoupled position: a fixed DOF


class Work(NamedTuple):
    """Scratch vectors of one step."""

    residual: np.ndarray  # R, then the Newton correction -Δ
    linear: np.ndarray  # M a₁ + (1+α)(K q₁ + C v₁), updated without products
    total: np.ndarray  # Σ Δ over the iterations
    predictor_force: np.ndarray  # K q₁ + C v₁ at the predictor, then at the converged trial
    solve: np.ndarray  # the decoupled solve's permuted vector


@kernel
def hht_step(scheme, max_iter, factor, matrices, string, params, cmd, state, surface, trial, work):
    """One HHT-α step by modified Newton with the pre-factorised effective matrix S.

    Solves M a₁ + (1+α) g(q₁, v₁) - α g₀ = 0 for a₁, with Newmark's q₁ = q + Δt v + Δt²((½-β)a + βa₁)
    and v₁ = v + Δt((1-γ)a + γa₁). Returns (iterations, relative residual, renewed); iterations >
    max_iter means not converged and the caller refactorises. ``state`` is not modified; the trial
    goes to ``trial``.

    An iterate that reaches iteration ``scheme.renew_at`` with a smaller residual than the one
    before renews the factor from its own tangent (:func:`renew_factor`) and goes on with it: a
    contact that stuck or broke loose in this step changes the tangent, and waiting for the step
    to fail or end costs more iterations than the factor (measured: with the Stribeck wall, 2000
    of 15 000 steps failed 8 iterations when the factor was renewed only after a step). An
    iterate moving away is no place to take a tangent (on the lab rig near its buckling load
    such renewals ended runs). ``renewed`` is 1 then, -1 if the renewed matrix was not positive
    definite (the factor is then unusable), else 0.

    The linear part of the residual, M a₁ + (1+α)(K q₁ + C v₁), is computed by products once per
    step and then updated without products: a correction Δ changes it by S_lin Δ, and S Δ = -R
    by construction, so S_lin Δ = -R - T Δ with T the tangent in S (its diagonal, the nodes'
    (w, θx) entries and the contact points' blocks).
    """
    q, v, a, fixed = state.q, state.v, state.a, string.fixed
    q1, v1, a1, g1 = trial.q, trial.v, trial.a, trial.g
    linear, total, residual, predictor = work.linear, work.total, work.residual, work.predictor_force
    g0, diagonal, solve_work, rows, position = state.g, factor.diagonal, work.solve, factor.rows, factor.position
    n = q.size
    dt, alpha, c0, c1 = scheme.dt, scheme.alpha, scheme.c0, scheme.c1
    scale = 1.0 + alpha
    for i in range(n):
        # predictor: constant acceleration over the step
        a1[i] = a[i]
        q1[i] = q[i] + dt * v[i] + dt * dt * 0.5 * a[i]
        v1[i] = v[i] + dt * a[i]
        if fixed[i]:
            q1[i] = 0.0
            v1[i] = 0.0
            a1[i] = 0.0
        linear[i] = 0.0
        total[i] = 0.0
    block_matvec_add(matrices.stiffness[0], matrices.stiffness[1], q1, 1.0, linear)
    block_matvec_add(matrices.damping[0], matrices.damping[1], v1, 1.0, linear)
    for i in range(n):
        predictor[i] = linear[i]
        linear[i] *= scale
    block_matvec_add(matrices.mass[0], matrices.mass[1], a1, 1.0, linear)
    relative = 0.0
    previous = math.inf
    renewed = 0
    for it in range(1, max_iter + 1):
        nonlinear_force(q1, v1, dt, string, params, cmd, state, surface, trial)
        worst = 0.0
        diverged = False
        for i in range(n):
            if fixed[i]:
                residual[i] = 0.0
                continue
            r = linear[i] + scale * g1[i] - alpha * g0[i]
            residual[i] = r
            if abs(r) > worst:
                worst = abs(r)
            elif r != r:  # NaN: the iteration left the physical range
                diverged = True
        if diverged or worst == math.inf:
            return max_iter + 1, math.inf, renewed
        relative = worst / scheme.force_scale
        if relative <= scheme.tolerance:
            # g₁ = K q₁ + C v₁ + f_nl - f_ext; the linear part moved by (K + c₁C) Σ Δ since the predictor
            block_matvec_add(factor.stiffness_damping[0], factor.stiffness_damping[1], total, 1.0, predictor)
            for i in range(n):
                g1[i] = 0.0 if fixed[i] else g1[i] + predictor[i]
            return it, relative, renewed
        if it == scheme.renew_at and relative < previous:  # only from an iterate the factor is approaching
            if not renew_factor(scheme, factor, string, params, cmd, trial):
                return max_iter + 1, math.inf, -1
            renewed = 1
        previous = relative
        for i in range(n):
            linear[i] -= residual[i]  # S_lin Δ = -R - T Δ, first part
        decoupled_solve(rows, position, residual, solve_work)
        for i in range(n):
            if fixed[i]:
                residual[i] = 0.0
                continue
            dq = -residual[i]
            q1[i] += dq
            v1[i] += c1 * dq
            a1[i] += c0 * dq
            total[i] += dq
            linear[i] -= diagonal[i] * dq
        add_contact_point_product(string, factor.point_tangent, residual, 1.0, linear)  # - T_points Δ, Δ = -residual
        add_roll_coupling_product(factor.roll_coupling, residual, linear)
    return max_iter + 1, relative, renewed


@kernel
def add_roll_coupling_product(roll_coupling, x, out):
    """out += C x, C the (w, θx) entries of each node (symmetric)."""
    for i in range(roll_coupling.size):
        o = N_DOF * i
        out[o + W] += roll_coupling[i] * x[o + TX]
        out[o + TX] += roll_coupling[i] * x[o + W]


@kernel
def renew_factor(scheme, factor, string, params, cmd, state):
    """factor ← Cholesky of S with the nonlinear tangent of ``state``. False if S is not SPD.

    The tangent is the diagonal and the (w, θx) rolling coupling at the nodes
    (:func:`tangent_diagonal`) and the element blocks of the contact points inside elements
    (:func:`contact_point_coefficients`).
    """
    tangent_diagonal(state.q, scheme.dt, scheme.c1, scheme.alpha, string, params, cmd, state, factor.diagonal,
                     factor.roll_coupling)
    matrix = with_diagonal(factor.base, factor.position, factor.diagonal)
    position = factor.position
    for i in range(factor.roll_coupling.size):  # lower band: row w, column θx, one apart
        matrix[position[N_DOF * i + W] - position[N_DOF * i + TX], position[N_DOF * i + TX]] += factor.roll_coupling[i]
    contact_point_coefficients(state.q, scheme.dt, scheme.c1, scheme.alpha, string, state, factor.point_tangent)
    add_contact_point_blocks(string, factor.point_tangent, factor.position, matrix)
    return factorise_pinned(matrix, factor.fixed_decoupled, factor.rows)


@kernel
def apply_hook_rate_limit(scheme, params, cmd, state):
    """Move the applied hook load toward its setpoint by at most the hoist's slew rate × Δt.

    With a WOB set-point (the autodriller, as drillers run it), the setpoint itself integrates
    the WOB error first: HL* ← HL + K_ad Δt (WOB - WOB_cmd), 0 ≤ HL* ≤ HL_max (the limit a
    hook-load command has) — a heavy bit is lifted, a light one lowered, off bottom the string
    is lowered until it tags; a WOB the hoist cannot reach leaves the hook at a limit, not beyond. Returns the hook load
    before the move (for a step that has to be undone).
    """
    hook = cmd[C_HOOK]
    wob_target = cmd[C_WOB_TARGET]
    if wob_target == wob_target:  # not NaN: autodriller on
        error = state.bit[B_WOB] - wob_target
        wanted = hook + params.drive.autodriller_gain * scheme.dt * error
        cmd[C_HOOK_TARGET] = min(max(0.0, wanted), params.drive.max_hook_load)
    step = params.drive.hook_load_rate * scheme.dt
    cmd[C_HOOK] = hook + min(max(cmd[C_HOOK_TARGET] - hook, -step), step)
    return hook


@kernel
def commit_step(string, params, state, surface, trial):
    """Make a converged trial the committed state, and carve the rock surface the bit left.

    The surface at the bit's angle is the deeper of where the bit is and where the previous
    blade left it (so off-bottom rotation cuts nothing); the velocity-weakening law instead
    advances its rock face by the drillability per turn: ΔU_rock = k_d W ΔΦ/2π.
    """
    bit_u = string.bit_dof
    previous_angle = state.q[bit_u + TX]
    state.q[:] = trial.q
    state.v[:] = trial.v
    state.a[:] = trial.a
    state.g[:] = trial.g
    state.wall_force[:, :] = trial.wall_force
    state.wall_stuck[:] = trial.wall_stuck
    state.normal[:] = trial.normal
    state.axial_force[:] = trial.axial_force
    state.drive[:] = trial.drive
    bit = state.bit
    pre_slope, rock = bit[B_PRE_SLOPE], bit[B_ROCK]
    bit[:] = trial.bit
    bit[B_PRE_SLOPE] = pre_slope
    angle, position = state.q[bit_u + TX], state.q[bit_u]
    if params.bit.law == BIT_RGD:
        behind = angle - 2.0 * math.pi / params.bit.blades
        carved = max(position, surface_at(behind, surface, pre_slope))
        surface_push(angle, carved, surface, params.bit.surface_step)
        bit[B_ROCK] = rock
    else:
        bit[B_ROCK] = rock + params.weakening.drillability * bit[B_WOB] * max(angle - previous_angle, 0.0) / (2.0 * math.pi)


@kernel
def advance_steps(n_steps, max_iter, scheme, factor, matrices, string, params, cmd, state, surface, trial, work,
                  counters):
    """Up to ``n_steps`` full steps, stopping before the first that stalls.

    The common case of :meth:`Simulator.advance` without a Python round trip per step; the factor
    renewals inside steps (:func:`hht_step`) are counted in ``counters[0]``. Returns the number of
    steps committed; the caller takes a stalled step through the slow path (refactorisation, then
    step halving). If a matrix renewed from an iterate is not positive definite, ``counters[1]``
    is set and the batch ends before that step (the factor is unusable until renewed).
    ``counters[2]`` adds up the Newton iterations of the committed steps.
    """
    for k in range(n_steps):
        hook = apply_hook_rate_limit(scheme, params, cmd, state)
        iterations, _, renewed = hht_step(scheme, max_iter, factor, matrices, string, params, cmd, state, surface,
                                          trial, work)
        if renewed < 0:
            cmd[C_HOOK] = hook
            counters[1] = 1
            return k
        counters[0] += renewed
        if iterations > max_iter:
            cmd[C_HOOK] = hook
            return k
        commit_step(string, params, state, surface, trial)
        counters[2] += iterations
    return n_steps
