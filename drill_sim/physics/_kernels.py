"""Every numba kernel of the physics: per-step nonlinear forces, band algebra, the HHT step.

The callers in :mod:`drill_sim.stepping` own all arrays; these functions only read their
inputs and write the outputs they are given, so the Python side stays the single owner of the
state. Scalar parameters travel in one float64 vector indexed by the ``P_*`` constants below,
the mutable scalar state of the bit and the drive in short vectors indexed by ``B_*``/``D_*``.

DOF layout and band storage: see :mod:`drill_sim.physics.elements` and
:mod:`drill_sim.linalg.banded`.
"""

from __future__ import annotations

import math

import numba
import numpy as np

NB = dict(cache=True, nogil=True, fastmath=False)

# --- scalar parameters (float64 vector) ---------------------------------------------------
P_MU_S = 0  # wall static friction μ_s
P_MU_K = 1  # wall kinetic friction μ_k
P_KP = 2  # drive speed-loop proportional gain [N·m·s/rad]
P_KI = 3  # drive speed-loop integral gain [N·m/rad]
P_TMAX = 4  # motor torque limit [N·m]
P_BLADES = 5  # n_b
P_RADIUS = 6  # a [m]
P_EPS = 7  # ε [Pa]
P_ZETA = 8  # ζ
P_SIGMA = 9  # σ [Pa]
P_ELL = 10  # ℓ [m]
P_MUB = 11  # bit-rock friction μ
P_GAMMA = 12  # γ
P_DF = 13  # wear-flat contact ramp depth [m]
P_KB = 14  # bit stick stiffness [N·m/rad]
P_VW_MUS = 15
P_VW_MUK = 16
P_VW_OMS = 17  # Stribeck speed [rad/s]
P_VW_KR = 18  # rock stiffness [N/m]
P_VW_KD = 19  # drillability [m/(N·rev)]
P_BIT_LAW = 20  # 0 = RGD, 1 = velocity weakening
P_WV = 21  # vertical weight W_v [N]
P_CB = 22  # bit stick damping [N·m·s/rad]
P_COUNT = 23

BIT_RGD = 0
BIT_VW = 1

# --- commands in force during a step ------------------------------------------------------
C_SPEED = 0  # ω_cmd [rad/s]
C_TORQUE = 1  # torque command [N·m]
C_HOOK = 2  # hook load applied this step [N] (already rate limited)
C_MODE = 3  # 0 speed loop, 1 torque
C_COUNT = 4

# --- bit state -----------------------------------------------------------------------------
B_TORQUE = 0  # elasto-plastic bit torque (resisting forward rotation positive) [N·m]
B_STUCK = 1  # 1 when the bit's stick spring holds
B_ROCK = 2  # rock face position under the bit (velocity-weakening law) [m]
B_REGIME = 3  # BitRegime value
B_WOB = 4  # [N]
B_TOB = 5  # [N·m]
B_DOC = 6  # depth of cut per revolution [m]
B_PRE_SLOPE = 7  # pre-history surface slope dU/dΦ before the first stored sample [m/rad]
B_COUNT = 8

# --- drive state ---------------------------------------------------------------------------
D_INTEGRAL = 0  # ∫(ω_cmd - ω) dt of the speed loop [rad]
D_MOTOR = 1  # motor torque applied [N·m]
D_COUNT = 2

REGIME_OFF_BOTTOM = 0
REGIME_CUTTING = 1
REGIME_STICK = 2
REGIME_SLIDING = 3

HIST_START = 0
HIST_COUNT = 1


# ===========================================================================================
# Band algebra. The kernels use two layouts derived from the LAPACK lower band ab[i-j, j]
# (see drill_sim.linalg.banded): the *row* layout of a Cholesky factor
# row[i, m] = L[i, i-bw+m] (m = bw is the diagonal) for solves, whose diagonal slot holds 1/L_ii
# (divisions are the slowest part of a thin-band solve), so the inner loops run on contiguous
# memory. Products use node blocks instead (block_matvec_add).


@numba.njit(**NB)
def band_rows_from_lapack(factor, out):
    """LAPACK lower band factor (pbtrf) → row layout used by :func:`band_cholesky_solve`."""
    bands, n = factor.shape
    bw = bands - 1
    for i in range(n):
        for m in range(bands):
            j = i - bw + m
            out[i, m] = factor[bw - m, j] if j >= 0 else 0.0
        out[i, bw] = 1.0 / out[i, bw]


@numba.njit(**NB)
def band_cholesky(ab, out):
    """Cholesky factor L (A = L Lᵀ) of a LAPACK lower band matrix into the row layout.

    Returns False if A is not positive definite.
    """
    bands, n = ab.shape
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


@numba.njit(**NB)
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


# ===========================================================================================
# Rock surface history for the RGD depth of cut


@numba.njit(**NB)
def surface_at(phi, hist_phi, hist_u, meta, pre_slope):
    """Rock surface (axial position reached) at bit angle ``phi``, by interpolation.

    The history is monotone in angle. Before the oldest sample, the pre-history of steady
    drilling at the initial depth of cut is used: U = U_oldest + slope (Φ - Φ_oldest).
    """
    size = hist_phi.size
    start, count = meta[HIST_START], meta[HIST_COUNT]
    first = start
    if phi <= hist_phi[first]:
        return hist_u[first] + pre_slope * (phi - hist_phi[first])
    last = (start + count - 1) % size
    if phi >= hist_phi[last]:
        return hist_u[last]
    lo, hi = 0, count - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if hist_phi[(start + mid) % size] <= phi:
            lo = mid
        else:
            hi = mid
    i0, i1 = (start + lo) % size, (start + hi) % size
    p0, p1 = hist_phi[i0], hist_phi[i1]
    w = (phi - p0) / (p1 - p0)
    return hist_u[i0] + w * (hist_u[i1] - hist_u[i0])


@numba.njit(**NB)
def surface_push(phi, u, hist_phi, hist_u, meta, min_step):
    """Append a sample once the bit has turned ``min_step`` past the newest one."""
    size = hist_phi.size
    start, count = meta[HIST_START], meta[HIST_COUNT]
    last = (start + count - 1) % size
    if phi < hist_phi[last] + min_step:
        return
    if count < size:
        idx = (start + count) % size
        meta[HIST_COUNT] = count + 1
    else:
        idx = start
        meta[HIST_START] = (start + 1) % size
    hist_phi[idx] = phi
    hist_u[idx] = u


# ===========================================================================================
# Nonlinear forces. Each adds its contribution to ``g`` = internal - external force.


_XY = (1, 5, 7, 11)  # element DOFs of the x-y bending plane (v1, θz1, v2, θz2)
_XZ = (2, 4, 8, 10)  # element DOFs of the x-z bending plane (w1, θy1, w2, θy2)


@numba.njit(**NB)
def _geometric_product(l, a0, a1, a2, a3, out):
    """out = K̂_g (a0..a3) for one bending plane, K̂_g = ∫N'ᵀN' dx (see elements.planar_geometric_stiffness)."""
    c = 1.0 / (30.0 * l)
    out[0] = c * (36.0 * a0 + 3.0 * l * a1 - 36.0 * a2 + 3.0 * l * a3)
    out[1] = c * (3.0 * l * a0 + 4.0 * l * l * a1 - 3.0 * l * a2 - l * l * a3)
    out[2] = -out[0]
    out[3] = c * (3.0 * l * a0 - l * l * a1 - 3.0 * l * a2 + 4.0 * l * l * a3)


@numba.njit(**NB)
def element_forces(q, v, length, axial_stiffness, flow_force, spin_inertia, g, axial_force):
    """Von Kármán axial-bending coupling (geometric stiffness) and gyroscopic forces.

    Element strain ε = (u2-u1)/l + qᵀK̂_g q/(2l) and tension P = EA ε + P_flow give the
    conservative forces P K̂_g q (lateral) and the axial correction EA qᵀK̂_g q/(2l) beyond the
    linear K. The gyroscopic force is Ω_e G v with the element's mean spin Ω_e and
    G[x-z, x-y] = -F R, G[x-y, x-z] = R F, R = ``spin_inertia[e]`` = ρI_p ∫ψᵀψ dx and
    F = diag(1, -1, 1, -1) (elements.gyroscopic_matrix). ``axial_force`` receives P.
    """
    n_el = length.size
    gy = np.empty(4)
    gz = np.empty(4)
    for e in range(n_el):
        o = 6 * e
        le = length[e]
        # x-y plane (v, θz); x-z plane in the flipped variables (w, -θy)
        v1, t1, v2, t2 = q[o + 1], q[o + 5], q[o + 7], q[o + 11]
        w1, s1, w2, s2 = q[o + 2], -q[o + 4], q[o + 8], -q[o + 10]
        _geometric_product(le, v1, t1, v2, t2, gy)
        _geometric_product(le, w1, s1, w2, s2, gz)
        quad = v1 * gy[0] + t1 * gy[1] + v2 * gy[2] + t2 * gy[3] + w1 * gz[0] + s1 * gz[1] + w2 * gz[2] + s2 * gz[3]
        ea = axial_stiffness[e]
        p = ea * ((q[o + 6] - q[o]) / le + 0.5 * quad / le) + flow_force[e]
        axial_force[e] = p
        extra = ea * 0.5 * quad / le
        g[o] -= extra
        g[o + 6] += extra
        g[o + 1] += p * gy[0]
        g[o + 5] += p * gy[1]
        g[o + 7] += p * gy[2]
        g[o + 11] += p * gy[3]
        g[o + 2] += p * gz[0]
        g[o + 4] -= p * gz[1]
        g[o + 8] += p * gz[2]
        g[o + 10] -= p * gz[3]
        spin = 0.5 * (v[o + 3] + v[o + 9])
        if spin == 0.0:
            continue
        r = spin_inertia[e]
        vy0, vy1, vy2, vy3 = v[o + 1], v[o + 5], v[o + 7], v[o + 11]
        # F·v_xz with v_xz = (ẇ1, θ̇y1, ẇ2, θ̇y2)
        fz0, fz1, fz2, fz3 = v[o + 2], -v[o + 4], v[o + 8], -v[o + 10]
        for i in range(4):
            ry = r[i, 0] * vy0 + r[i, 1] * vy1 + r[i, 2] * vy2 + r[i, 3] * vy3
            rz = r[i, 0] * fz0 + r[i, 1] * fz1 + r[i, 2] * fz2 + r[i, 3] * fz3
            sign = 1.0 if i % 2 == 0 else -1.0
            # rows of the x-z dofs: -F R v_xy; rows of the x-y dofs: R F v_xz
            g[o + _XZ[i]] -= spin * sign * ry
            g[o + _XY[i]] += spin * rz


@numba.njit(**NB)
def wall_forces(q, v, q0, clearance, radius, k_wall, c_wall, k_stick, c_stick, mu_s, mu_k, f_t0, stuck0, g, f_t,
                stuck, normal):
    """Borehole contact (eq 9, force toward the axis) and elasto-plastic wall friction.

    Friction opposes the contact point's slip s = (t·Δc + R_c Δθx, Δu) over the step, with t
    the circumferential direction. A stick spring k_t carries the friction while
    |F| ≤ μ_s F_n (stuck) or μ_k F_n (after slipping); beyond it the contact slides at μ_k F_n.
    This return mapping sticks exactly, and re-sticks when the slip reverses. A stuck contact
    also carries the damping c_t·ṡ (critical for the node's torsion, see model.py), so that
    the stick spring, a regularisation, does not ring; only the elastic part is history.
    """
    n_nodes = clearance.size
    for i in range(n_nodes):
        o = 6 * i
        y, z = q[o + 1], q[o + 2]
        r = math.sqrt(y * y + z * z)
        pen = r - clearance[i]
        if pen <= 0.0 or r == 0.0:
            normal[i] = 0.0
            f_t[i, 0] = 0.0
            f_t[i, 1] = 0.0
            stuck[i] = 0
            continue
        ny, nz = y / r, z / r
        ty, tz = -nz, ny
        rate = ny * v[o + 1] + nz * v[o + 2]
        fn = k_wall[i] * pen + c_wall[i] * rate
        if fn < 0.0:
            fn = 0.0
        normal[i] = fn
        g[o + 1] += fn * ny
        g[o + 2] += fn * nz
        slip_c = ty * (q[o + 1] - q0[o + 1]) + tz * (q[o + 2] - q0[o + 2]) + radius[i] * (q[o + 3] - q0[o + 3])
        slip_a = q[o] - q0[o]
        rate_c = ty * v[o + 1] + tz * v[o + 2] + radius[i] * v[o + 3]
        elastic_c = f_t0[i, 0] - k_stick[i] * slip_c
        elastic_a = f_t0[i, 1] - k_stick[i] * slip_a
        trial_c = elastic_c - c_stick[i] * rate_c
        trial_a = elastic_a - c_stick[i] * v[o]
        size = math.sqrt(trial_c * trial_c + trial_a * trial_a)
        capacity = (mu_s if stuck0[i] else mu_k) * fn
        if size <= capacity:
            fc, fa = trial_c, trial_a
            f_t[i, 0] = elastic_c
            f_t[i, 1] = elastic_a
            stuck[i] = 1
        else:
            scale = mu_k * fn / size
            fc, fa = trial_c * scale, trial_a * scale
            f_t[i, 0] = fc
            f_t[i, 1] = fa
            stuck[i] = 0
        # friction acts on the pipe at the contact point: lateral along t, torque R_c F_c, axial
        g[o + 1] -= fc * ty
        g[o + 2] -= fc * tz
        g[o + 3] -= radius[i] * fc
        g[o] -= fa


@numba.njit(**NB)
def bit_forces(q, v, q0, bit_dof, p, bit0, hist_phi, hist_u, meta, g, bit):
    """Bit-rock forces on the last node: weight W (axial) and torque T (on θx).

    RGD (eqs 12-16): d = n_b (U - surface(Φ - 2π/n_b)); W = ζεad + aℓσ·min(1, d/d_f) and a
    torque capacity ½εa²d + ½μγa·W_f while d > 0; nothing off bottom. Velocity weakening:
    W = k_r max(0, U - U_rock), capacity ½γa W μ(Ω). In both, an elasto-plastic stick spring
    k_b holds the bit below capacity (the set-valued stick regime made single-valued with a
    stiffness whose error, T/k_b of angle, is tested), and the bit slides at capacity beyond it.
    """
    u_dof = bit_dof
    t_dof = bit_dof + 3
    uu, phi, omega = q[u_dof], q[t_dof], v[t_dof]
    dphi = phi - q0[t_dof]
    a = p[P_RADIUS]
    rgd = p[P_BIT_LAW] == BIT_RGD
    if rgd:  # engagement: depth of cut per revolution below the surface the last blade left
        engagement = p[P_BLADES] * (uu - surface_at(phi - 2.0 * math.pi / p[P_BLADES], hist_phi, hist_u, meta,
                                                    bit0[B_PRE_SLOPE]))
    else:  # engagement: how far the bit presses into the rock face
        engagement = uu - bit0[B_ROCK]
    if engagement <= 0.0:
        bit[B_TORQUE] = 0.0
        bit[B_STUCK] = 0.0
        bit[B_REGIME] = REGIME_OFF_BOTTOM
        bit[B_WOB] = 0.0
        bit[B_TOB] = 0.0
        bit[B_DOC] = 0.0
        return
    if rgd:
        d = engagement
        w_flat = a * p[P_ELL] * p[P_SIGMA] * min(1.0, d / p[P_DF])
        w_cut = p[P_ZETA] * p[P_EPS] * a * d
        weight = w_cut + w_flat
        t_flat = 0.5 * p[P_MUB] * p[P_GAMMA] * a * w_flat
        forward = 0.5 * p[P_EPS] * a * a * d + t_flat
        backward = t_flat
    else:
        weight = p[P_VW_KR] * engagement
        mu = p[P_VW_MUK] + (p[P_VW_MUS] - p[P_VW_MUK]) * math.exp(-abs(omega) / p[P_VW_OMS])
        forward = 0.5 * p[P_GAMMA] * a * weight * (p[P_VW_MUS] if bit0[B_STUCK] > 0.5 else mu)
        backward = forward
        d = p[P_VW_KD] * weight
    elastic = bit0[B_TORQUE] + p[P_KB] * dphi
    trial = elastic + p[P_CB] * omega  # the stick spring is critically damped (see pack_parameters)
    if trial > forward:
        torque = elastic = forward
        stuck = 0.0
        regime = REGIME_CUTTING if d > p[P_DF] or not rgd else REGIME_SLIDING
    elif trial < -backward:
        torque = elastic = -backward
        stuck = 0.0
        regime = REGIME_SLIDING
    else:
        torque = trial
        stuck = 1.0
        regime = REGIME_STICK
    g[u_dof] += weight
    g[t_dof] += torque
    bit[B_TORQUE] = elastic
    bit[B_STUCK] = stuck
    bit[B_REGIME] = regime
    bit[B_WOB] = weight
    bit[B_TOB] = torque
    bit[B_DOC] = d


@numba.njit(**NB)
def drive_forces(v, dt, p, cmd, drive0, g, drive):
    """Top-drive motor torque on θx of node 0 and the hook-side axial force on u of node 0.

    Speed mode: PI loop T = K_p e + K_i ∫e dt on e = ω_cmd - ω_td, saturated at ±T_max with
    conditional integration (the integral freezes while saturated: anti-windup, as VFDs do).
    """
    if cmd[C_MODE] == 0.0:
        error = cmd[C_SPEED] - v[3]
        integral = drive0[D_INTEGRAL] + dt * error
        torque = p[P_KP] * error + p[P_KI] * integral
        limit = p[P_TMAX]
        if torque > limit:
            torque = limit
            integral = drive0[D_INTEGRAL]
        elif torque < -limit:
            torque = -limit
            integral = drive0[D_INTEGRAL]
    else:
        integral = drive0[D_INTEGRAL]
        torque = min(max(cmd[C_TORQUE], -p[P_TMAX]), p[P_TMAX])
    drive[D_INTEGRAL] = integral
    drive[D_MOTOR] = torque
    g[3] -= torque
    g[0] -= p[P_WV] - cmd[C_HOOK]


@numba.njit(**NB)
def nonlinear_force(q, v, q0, dt, constant_force, length, axial_stiffness, flow_force, spin_inertia, clearance, radius,
                    k_wall, c_wall, k_stick, c_stick, bit_dof, p, cmd, f_t0, stuck0, bit0, drive0, hist_phi, hist_u, meta, g,
                    f_t, stuck, normal, bit, drive, axial_force):
    """g = f_nl(q, v) - f_ext: every force but inertia and the linear K q + C v."""
    for i in range(g.size):
        g[i] = -constant_force[i]
    element_forces(q, v, length, axial_stiffness, flow_force, spin_inertia, g, axial_force)
    wall_forces(q, v, q0, clearance, radius, k_wall, c_wall, k_stick, c_stick, p[P_MU_S], p[P_MU_K], f_t0, stuck0, g,
                f_t, stuck, normal)
    bit_forces(q, v, q0, bit_dof, p, bit0, hist_phi, hist_u, meta, g, bit)
    drive_forces(v, dt, p, cmd, drive0, g, drive)


@numba.njit(**NB)
def net_force(q, v, q0, dt, stiffness, damping, constant_force, fixed, length, axial_stiffness, flow_force,
              spin_inertia, clearance, radius, k_wall, c_wall, k_stick, c_stick, bit_dof, p, cmd, f_t0, stuck0, bit0,
              drive0, hist_phi, hist_u, meta, g, f_t, stuck, normal, bit, drive, axial_force):
    """g(q, v) = K q + C v + f_nl(q, v) - f_ext: everything but inertia, for the given trial.

    K and C are (diagonal, neighbour) node blocks (banded.to_blocks).
    """
    nonlinear_force(q, v, q0, dt, constant_force, length, axial_stiffness, flow_force, spin_inertia, clearance, radius,
                    k_wall, c_wall, k_stick, c_stick, bit_dof, p, cmd, f_t0, stuck0, bit0, drive0, hist_phi, hist_u, meta, g,
                    f_t, stuck, normal, bit, drive, axial_force)
    block_matvec_add(stiffness[0], stiffness[1], q, 1.0, g)
    block_matvec_add(damping[0], damping[1], v, 1.0, g)
    for i in range(g.size):
        if fixed[i]:
            g[i] = 0.0


# ===========================================================================================
# HHT-α step


@numba.njit(**NB)
def hht_step(dt, alpha, beta, gamma, tol, max_iter, position, factor, factor_diagonal, q, v, a, g_prev, mass, stiffness,
             damping,
             stiffness_damping, constant_force, fixed, length, axial_stiffness, flow_force, spin_inertia, clearance,
             radius, k_wall, c_wall, k_stick, c_stick, bit_dof, p, cmd, f_t0, stuck0, bit0, drive0, hist_phi, hist_u, meta, q1,
             v1, a1, g1, f_t, stuck, normal, bit, drive, axial_force, residual, linear, total, nonlin, work_a, work_b,
             force_scale):
    """One HHT-α step by modified Newton with the pre-factorised effective matrix S.

    Solves M a₁ + (1+α) g(q₁, v₁) - α g₀ = 0 with Newmark's q₁, v₁ in terms of a₁. Returns
    (iterations, relative residual); iterations > max_iter means not converged and the caller
    refactorises. The committed state (q, v, a, g_prev, *0) is not modified; the trial goes to
    q1, v1, a1, g1 and the other outputs.

    M, K, C and ``stiffness_damping`` = K + c₁C are (diagonal, neighbour) node blocks for the
    products; S's factor is in the decoupled band order ``position`` for the solve.
    The linear part of the residual, M a₁ + (1+α)(K q₁ + C v₁), is computed by products once
    per step and then updated without products: a correction Δ changes it by S_lin Δ, and
    S Δ = -R by construction, so S_lin Δ = -R - D Δ with D the tangent diagonal in S.
    """
    n = q.size
    c0 = 1.0 / (beta * dt * dt)
    c1 = gamma / (beta * dt)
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
    block_matvec_add(stiffness[0], stiffness[1], q1, 1.0, linear)
    block_matvec_add(damping[0], damping[1], v1, 1.0, linear)
    for i in range(n):
        g1[i] = linear[i]  # K q₁ + C v₁ at the predictor, kept for g₁
        linear[i] *= scale
    block_matvec_add(mass[0], mass[1], a1, 1.0, linear)
    relative = 0.0
    for it in range(1, max_iter + 1):
        nonlinear_force(q1, v1, q, dt, constant_force, length, axial_stiffness, flow_force, spin_inertia, clearance,
                        radius, k_wall, c_wall, k_stick, c_stick, bit_dof, p, cmd, f_t0, stuck0, bit0, drive0, hist_phi, hist_u,
                        meta, nonlin, f_t, stuck, normal, bit, drive, axial_force)
        worst = 0.0
        for i in range(n):
            if fixed[i]:
                residual[i] = 0.0
                continue
            r = linear[i] + scale * nonlin[i] - alpha * g_prev[i]
            residual[i] = r
            if abs(r) > worst:
                worst = abs(r)
        relative = worst / force_scale
        if relative <= tol:
            # g₁ = K q₁ + C v₁ + f_nl - f_ext; the linear part moved by (K + c₁C) Σ Δ since the predictor
            block_matvec_add(stiffness_damping[0], stiffness_damping[1], total, 1.0, g1)
            for i in range(n):
                g1[i] = 0.0 if fixed[i] else g1[i] + nonlin[i]
            return it, relative
        for i in range(n):
            linear[i] -= residual[i]  # S_lin Δ = -R - D Δ, first part
        decoupled_solve(factor, position, residual, work_a)
        for i in range(n):
            if fixed[i]:
                continue
            dq = -residual[i]
            q1[i] += dq
            v1[i] += c1 * dq
            a1[i] += c0 * dq
            total[i] += dq
            linear[i] -= factor_diagonal[i] * dq
    return max_iter + 1, relative


@numba.njit(**NB)
def tangent_diagonal(q, dt, clearance, radius, k_wall, c_wall, k_stick, c_stick, stuck, normal, bit_dof, p, cmd, bit,
                     c1, alpha, out):
    """Diagonal of the nonlinear tangent in the state (q, stuck, normal, bit): what S adds to K.

    Contact: the diagonal of k n nᵀ + (F_n/r)(I - n nᵀ) (normal spring; the hoop stiffness of
    a pipe moved along the round wall). Stick springs and their damping only where the contact
    is stuck now, since a sliding contact has none. The bit: cutting stiffness n_b ζ ε a (and
    the wear-flat ramp while it builds), its stick spring while stuck. The drive's PI loop.
    The modified Newton iteration only needs S close; it is refactorised when steps stall.
    """
    for i in range(out.size):
        out[i] = 0.0
    scale = 1.0 + alpha
    for i in range(clearance.size):
        o = 6 * i
        r = math.sqrt(q[o + 1] ** 2 + q[o + 2] ** 2)
        if r > clearance[i]:
            ny, nz = q[o + 1] / r, q[o + 2] / r
            normal_stiffness = k_wall[i] + c1 * c_wall[i]
            hoop = normal[i] / r
            out[o + 1] += scale * (normal_stiffness * ny * ny + hoop * nz * nz)
            out[o + 2] += scale * (normal_stiffness * nz * nz + hoop * ny * ny)
            if stuck[i]:
                out[o] += scale * (k_stick[i] + c1 * c_stick[i])
                out[o + 3] += scale * (k_stick[i] + c1 * c_stick[i]) * radius[i] ** 2
    if p[P_BIT_LAW] == BIT_RGD:
        if bit[B_REGIME] != REGIME_OFF_BOTTOM:
            out[bit_dof] += scale * p[P_BLADES] * p[P_ZETA] * p[P_EPS] * p[P_RADIUS]
            if bit[B_DOC] < p[P_DF]:  # wear flats still building up: steep W_f(d)
                out[bit_dof] += scale * p[P_BLADES] * p[P_RADIUS] * p[P_ELL] * p[P_SIGMA] / p[P_DF]
    elif bit[B_REGIME] != REGIME_OFF_BOTTOM:
        out[bit_dof] += scale * p[P_VW_KR]
    if bit[B_STUCK] > 0.5:
        out[bit_dof + 3] += scale * (p[P_KB] + c1 * p[P_CB])
    if cmd[C_MODE] == 0.0:
        # T = K_p e + K_i (z + dt e), e = ω_cmd - ω₁, ∂ω₁/∂q₁ = c1
        out[3] += scale * (p[P_KP] + p[P_KI] * dt) * c1


@numba.njit(**NB)
def refactorise(base, position, fixed_decoupled, diagonal, factor):
    """factor ← Cholesky of base + diag(diagonal) (node-major diagonal, decoupled-order base),
    with the rows and columns of fixed DOFs replaced by the identity. False if not SPD."""
    bands, n = base.shape
    matrix = base.copy()
    for i in range(n):
        matrix[0, position[i]] += diagonal[i]
    for i in range(n):
        if fixed_decoupled[i]:
            for k in range(bands):
                matrix[k, i] = 0.0
                if k > 0 and i - k >= 0:
                    matrix[k, i - k] = 0.0
            matrix[0, i] = 1.0
    return band_cholesky(matrix, factor)


@numba.njit(**NB)
def commit_step(p, surface_step, bit_dof, q, v, a, g, f_t0, stuck0, normal0, axial0, bit0, drive0, hist_phi, hist_u,
                meta, q1, v1, a1, g1, f_t, stuck, normal, axial_force, bit, drive):
    """Make a converged trial the committed state, and carve the rock surface the bit left.

    The surface at the bit's angle is the deeper of where the bit is and where the previous
    blade left it (so off-bottom rotation cuts nothing); the velocity-weakening law instead
    advances its rock face by the drillability per turn.
    """
    previous_angle = q[bit_dof + 3]
    q[:] = q1
    v[:] = v1
    a[:] = a1
    g[:] = g1
    f_t0[:, :] = f_t
    stuck0[:] = stuck
    normal0[:] = normal
    axial0[:] = axial_force
    drive0[:] = drive
    pre_slope, rock = bit0[B_PRE_SLOPE], bit0[B_ROCK]
    bit0[:] = bit
    bit0[B_PRE_SLOPE] = pre_slope
    angle, position = q[bit_dof + 3], q[bit_dof]
    if p[P_BIT_LAW] == BIT_RGD:
        behind = angle - 2.0 * math.pi / p[P_BLADES]
        carved = max(position, surface_at(behind, hist_phi, hist_u, meta, pre_slope))
        surface_push(angle, carved, hist_phi, hist_u, meta, surface_step)
        bit0[B_ROCK] = rock
    else:
        bit0[B_ROCK] = rock + p[P_VW_KD] * bit0[B_WOB] * max(angle - previous_angle, 0.0) / (2.0 * math.pi)


@numba.njit(**NB)
def advance_steps(n_steps, hook_target, hook_rate_step, surface_step, dt, alpha, beta, gamma, tol, max_iter, position,
                  factor, factor_diagonal, q, v, a, g_prev, mass, stiffness, damping, stiffness_damping, constant_force,
                  fixed, length, axial_stiffness, flow_force, spin_inertia, clearance, radius, k_wall, c_wall,
                  k_stick, c_stick, bit_dof, p, cmd, f_t0, stuck0, normal0, axial0, bit0, drive0, hist_phi, hist_u,
                  meta, q1, v1, a1, g1, f_t, stuck, normal, bit, drive, axial_force, residual, linear, total, nonlin,
                  work_a, work_b, force_scale, base, fixed_decoupled, refactor_after, counters):
    """Up to ``n_steps`` full steps, stopping before the first that stalls.

    The common case of :meth:`Simulator.advance` without a Python round trip per step. After a
    step that took more than ``refactor_after`` iterations the factor is renewed from the new
    state's tangent (``counters[0]`` counts these); a band of half-width 3 costs about a solve.
    Returns the number of steps committed; the caller takes a stalled step through the slow
    path (refactorisation, then step halving).
    """
    c1 = gamma / (beta * dt)
    for k in range(n_steps):
        hook = cmd[C_HOOK]
        cmd[C_HOOK] = hook + min(max(hook_target - hook, -hook_rate_step), hook_rate_step)
        iterations, _ = hht_step(dt, alpha, beta, gamma, tol, max_iter, position, factor, factor_diagonal, q, v, a,
                                 g_prev, mass, stiffness, damping, stiffness_damping, constant_force, fixed, length,
                                 axial_stiffness, flow_force, spin_inertia, clearance, radius, k_wall, c_wall, k_stick,
                                 c_stick, bit_dof, p, cmd, f_t0, stuck0, bit0, drive0, hist_phi, hist_u, meta, q1, v1,
                                 a1, g1, f_t, stuck, normal, bit, drive, axial_force, residual, linear, total, nonlin,
                                 work_a, work_b, force_scale)
        if iterations > max_iter:
            cmd[C_HOOK] = hook
            return k
        commit_step(p, surface_step, bit_dof, q, v, a, g_prev, f_t0, stuck0, normal0, axial0, bit0, drive0, hist_phi,
                    hist_u, meta, q1, v1, a1, g1, f_t, stuck, normal, axial_force, bit, drive)
        if iterations > refactor_after:
            tangent_diagonal(q, dt, clearance, radius, k_wall, c_wall, k_stick, c_stick, stuck0, normal0, bit_dof, p,
                             cmd, bit0, c1, alpha, factor_diagonal)
            if refactorise(base, position, fixed_decoupled, factor_diagonal, factor):
                counters[0] += 1
            else:
                return k + 1
    return n_steps


@numba.njit(**NB)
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


@numba.njit(**NB)
def _forward_row(rows, work, r):
    work[r] = (work[r] - rows[r, 0] * work[r - 3] - rows[r, 1] * work[r - 2] - rows[r, 2] * work[r - 1]) * rows[r, 3]


@numba.njit(**NB)
def _backward_row(rows, work, r):
    x = work[r] * rows[r, 3]
    work[r] = x
    work[r - 1] -= rows[r, 2] * x
    work[r - 2] -= rows[r, 1] * x
    work[r - 3] -= rows[r, 0] * x


@numba.njit(**NB)
def decoupled_solve(rows, position, b, work):
    """Solve S x = b in place for S factorised in the decoupled order with half-bandwidth 3.

    Same result as gathering b into that order and calling :func:`band_cholesky_solve`, but the four independent
    chains (axial, torsion, the two bending planes) advance node by node together, so their
    dependency chains overlap in the processor instead of running one after another; the
    factor entries that would cross between chains are zero, which makes the row updates safe.
    """
    n_dof = b.size
    n = n_dof // 6
    for i in range(n_dof):
        work[position[i]] = b[i]
    for r in range(3):  # the first rows of the axial chain have no predecessors
        s = work[r]
        for m in range(3 - r, 3):
            s -= rows[r, m] * work[r - 3 + m]
        work[r] = s * rows[r, 3]
    for i in range(n):
        if i >= 3:
            _forward_row(rows, work, i)
        _forward_row(rows, work, n + i)
        _forward_row(rows, work, 2 * n + 2 * i)
        _forward_row(rows, work, 2 * n + 2 * i + 1)
        _forward_row(rows, work, 4 * n + 2 * i)
        _forward_row(rows, work, 4 * n + 2 * i + 1)
    for i in range(n - 1, -1, -1):
        _backward_row(rows, work, 4 * n + 2 * i + 1)
        _backward_row(rows, work, 4 * n + 2 * i)
        _backward_row(rows, work, 2 * n + 2 * i + 1)
        _backward_row(rows, work, 2 * n + 2 * i)
        _backward_row(rows, work, n + i)
        if i >= 3:
            _backward_row(rows, work, i)
    for r in range(2, -1, -1):
        x = work[r] * rows[r, 3]
        work[r] = x
        for m in range(3 - r, 3):
            work[r - 3 + m] -= rows[r, m] * x
    for i in range(n_dof):
        b[i] = work[position[i]]
