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
                                       node_friction_stiffness, nonlinear_force, surface_at, surface_push,
                                       tangent_diagonal)
from drill_sim.physics.bundles import B_PRE_SLOPE, B_ROCK, B_WOB, BIT_RGD, C_HOOK, C_HOOK_TARGET, C_WOB_TARGET
from drill_sim.physics.dofs import N_DOF, TX, V, W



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
    switch_updates: bool = True  # update the factor for wall contacts that switch stick/slip (update_for_switches)


class LinearMatrices(NamedTuple):
    """M, K, C as (diagonal, neighbour) node blocks (banded.to_blocks), for products."""

    mass: tuple
    stiffness: tuple
    damping: tuple


class FactorUpdates(NamedTuple):
    """Rank-one updates of a factor for the wall contacts that switched stick/slip since it was made.

    The matrix iterated with is S' = S + Σⱼ δⱼ uⱼ uⱼᵀ, uⱼ the circumferential slip direction
    c = (-n_z, n_y, R_c) on (v, w, θx) of node ``node[j]`` and δⱼ the change of its friction
    stiffness (:func:`update_for_switches`); S'⁻¹ is applied by Sherman-Morrison, one update
    after the other: x ← x - wⱼ γⱼ (uⱼᵀ x), wⱼ = S'ⱼ₋₁⁻¹ uⱼ, γⱼ = δⱼ / (1 + δⱼ uⱼᵀ wⱼ).
    """

    vectors: np.ndarray  # (capacity, n_dof) the wⱼ
    node: np.ndarray  # (capacity,) int64
    shape: np.ndarray  # (capacity, 3) uⱼ on (v, w, θx)
    delta: np.ndarray  # (capacity,) δⱼ [N/m]
    gain: np.ndarray  # (capacity,) γⱼ [N/m]
    used: np.ndarray  # (1,) int64, how many of the updates are in force
    stiffness: np.ndarray  # per node: the friction stiffness (1+α) k_c that S' holds there [N/m]
    stuck: np.ndarray  # per node, int8: the stick state S' holds there


class Factor(NamedTuple):
    """The effective matrix S = c₀M + (1+α)(K + c₁C) + T and its Cholesky factor.

    T, the nonlinear tangent, is a diagonal at the nodes, a (w, θx) entry per node and the
    contact points' element blocks. ``updates`` changes S for contacts that switched since.
    """

    rows: np.ndarray  # factor of S in the decoupled order, row layout (linalg._kernels)
    diagonal: np.ndarray  # T's diagonal at the nodes, node-major
    roll_coupling: np.ndarray  # T's (w, θx) entry of each node (physics._kernels.tangent_diagonal)
    point_tangent: np.ndarray  # T's contact point blocks (physics._kernels.contact_point_coefficients)
    base: np.ndarray  # c₀M + (1+α)(K + c₁C) in decoupled lower band storage (no tangent)
    stiffness_damping: tuple  # K + c₁C as node blocks
    position: np.ndarray  # node-major DOF → decoupled position (banded.decoupled_order)
    fixed_decoupled: np.ndarray  # bool per decoupled position: a fixed DOF
    updates: FactorUpdates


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
    definite (the factor is then unusable), else 0. Every other iteration updates S for the node
    contacts whose stick state in the iterate is not the one S holds (:func:`update_for_switches`,
    with ``scheme.switch_updates``); a step that finds the updates full first renews the factor
    from the committed state.

    The linear part of the residual, M a₁ + (1+α)(K q₁ + C v₁), is computed by products once per
    step and then updated without products: a correction Δ changes it by S_lin Δ, and S' Δ = -R
    by construction, so S_lin Δ = -R - T Δ - D Δ with T the tangent in S (its diagonal, the
    nodes' (w, θx) entries and the contact points' blocks) and D its updates (FactorUpdates).
    """
    q, v, a, fixed = state.q, state.v, state.a, string.fixed
    q1, v1, a1, g1 = trial.q, trial.v, trial.a, trial.g
    linear, total, residual, predictor = work.linear, work.total, work.residual, work.predictor_force
    g0, diagonal, solve_work = state.g, factor.diagonal, work.solve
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
    updates = factor.updates
    if scheme.switch_updates and updates.used[0] == updates.node.size:  # full: start afresh from the committed state
        if not renew_factor(scheme, factor, string, params, cmd, state):
            return max_iter + 1, math.inf, -1
        renewed = 1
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
        elif scheme.switch_updates:
            update_for_switches(scheme, factor, string, trial, solve_work)
        previous = relative
        for i in range(n):
            linear[i] -= residual[i]  # S_lin Δ = -R - T Δ - D Δ, first part
        solve_updated(factor, residual, solve_work)
        add_update_product(updates, residual, linear)  # - D Δ, Δ = -residual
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
def solve_updated(factor, x, work):
    """x ← S'⁻¹ x: the factor's solve, then its rank-one updates one after the other (FactorUpdates)."""
    decoupled_solve(factor.rows, factor.position, x, work)
    updates = factor.updates
    for j in range(updates.used[0]):
        o = N_DOF * updates.node[j]
        along = updates.shape[j, 0] * x[o + V] + updates.shape[j, 1] * x[o + W] + updates.shape[j, 2] * x[o + TX]
        step = updates.gain[j] * along
        w = updates.vectors[j]
        for i in range(x.size):
            x[i] -= w[i] * step


@kernel
def add_update_product(updates, x, out):
    """out += D x, D = Σⱼ δⱼ uⱼ uⱼᵀ the factor's updates."""
    for j in range(updates.used[0]):
        o = N_DOF * updates.node[j]
        u_v, u_w, u_tx = updates.shape[j, 0], updates.shape[j, 1], updates.shape[j, 2]
        step = updates.delta[j] * (u_v * x[o + V] + u_w * x[o + W] + u_tx * x[o + TX])
        out[o + V] += u_v * step
        out[o + W] += u_w * step
        out[o + TX] += u_tx * step


@kernel
def update_for_switches(scheme, factor, string, trial, work):
    """Update S' for every node contact whose stick state in ``trial`` is not the one S' holds.

    A wall contact that sticks or breaks loose within a step changes its friction stiffness
    (1+α) k_c along its slip direction c by the stick spring and damper, k_t + c₁c_t, a large
    share of that direction's diagonal; the modified Newton iteration on the old factor then
    converges linearly, and a step with one such switch took 6.3 iterations where the tangent
    of its own converged state takes 3.0 (default.yaml with the Stribeck wall, measured). So
    each switch adds δ c cᵀ, δ the change of (1+α) k_c (:func:`node_friction_stiffness` at the
    iterate), as a rank-one update (FactorUpdates): one solve instead of the factorisation
    (measured: 12 against 45 µs). An update that would leave S' near singular
    (1 + δ cᵀS'⁻¹c < 0.05) is not made; once the updates are full the next step renews the
    factor from its committed state (:func:`hht_step`). Contact points inside elements keep
    the factor as it is.
    """
    updates, fixed = factor.updates, string.fixed
    scale = 1.0 + scheme.alpha
    capacity = updates.node.size
    for i in range(updates.stuck.size):
        if trial.wall_stuck[i] == updates.stuck[i]:
            continue
        updates.stuck[i] = trial.wall_stuck[i]  # also when no update is made: not tried again every iteration
        k = updates.used[0]
        if k == capacity:
            continue
        o = N_DOF * i
        r, _, _, circumferential, _ = node_friction_stiffness(i, trial.q, trial.v, scheme.dt, scheme.c1, string, trial)
        delta = scale * circumferential - updates.stiffness[i]
        if delta == 0.0 or r == 0.0:
            continue
        ny, nz = trial.q[o + V] / r, trial.q[o + W] / r  # also for a contact that has just left the wall
        u_v = 0.0 if fixed[o + V] else -nz
        u_w = 0.0 if fixed[o + W] else ny
        u_tx = 0.0 if fixed[o + TX] else string.contact_radius[i]
        w = updates.vectors[k]
        w[:] = 0.0
        w[o + V], w[o + W], w[o + TX] = u_v, u_w, u_tx
        solve_updated(factor, w, work)  # S'⁻¹ c with the updates made so far
        denominator = 1.0 + delta * (u_v * w[o + V] + u_w * w[o + W] + u_tx * w[o + TX])
        if denominator < 0.05:
            continue
        updates.node[k] = i
        updates.shape[k, 0], updates.shape[k, 1], updates.shape[k, 2] = u_v, u_w, u_tx
        updates.delta[k] = delta
        updates.gain[k] = delta / denominator
        updates.stiffness[i] += delta
        updates.used[0] = k + 1


@kernel
def reset_updates(scheme, factor, string, state):
    """No updates; S' holds each node contact's friction stiffness and stick state of ``state``."""
    updates = factor.updates
    updates.used[0] = 0
    scale = 1.0 + scheme.alpha
    for i in range(updates.stuck.size):
        _, _, _, circumferential, _ = node_friction_stiffness(i, state.q, state.v, scheme.dt, scheme.c1, string, state)
        updates.stiffness[i] = scale * circumferential
        updates.stuck[i] = state.wall_stuck[i]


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
    reset_updates(scheme, factor, string, state)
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
