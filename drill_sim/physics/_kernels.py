"""Every numba kernel of the physics: per-step nonlinear forces, band algebra, the HHT step.

The callers in :mod:`drill_sim.stepping` own all arrays; these functions only read their
inputs and write the outputs they are given, so the Python side stays the single owner of the
state. Scalar parameters travel in one float64 vector indexed by the ``P_*`` constants below,
the mutable scalar state of the bit and the drive in short vectors indexed by ``B_*``/``D_*``.

DOF layout and band storage: see :mod:`drill_sim.physics.elements` and
:mod:`drill_sim.stepping.banded`.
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
P_COUNT = 22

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
# Band algebra (lower symmetric band, ab[i - j, j] = A[i, j])


@numba.njit(**NB)
def band_cholesky(ab):
    """In-place Cholesky factor L (A = L Lᵀ) of a lower band matrix; returns False if not SPD."""
    bands, n = ab.shape
    bw = bands - 1
    for j in range(n):
        d = ab[0, j]
        for k in range(max(0, j - bw), j):
            d -= ab[j - k, k] * ab[j - k, k]
        if d <= 0.0:
            return False
        d = math.sqrt(d)
        ab[0, j] = d
        for i in range(j + 1, min(n, j + bw + 1)):
            s = ab[i - j, j]
            for k in range(max(0, i - bw), j):
                s -= ab[i - k, k] * ab[j - k, k]
            ab[i - j, j] = s / d
    return True


@numba.njit(**NB)
def band_cholesky_solve(factor, b):
    """Solve L Lᵀ x = b in place with the factor from :func:`band_cholesky` (pbtrs)."""
    bands, n = factor.shape
    bw = bands - 1
    for i in range(n):
        s = b[i]
        for k in range(max(0, i - bw), i):
            s -= factor[i - k, k] * b[k]
        b[i] = s / factor[0, i]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for k in range(i + 1, min(n, i + bw + 1)):
            s -= factor[k - i, i] * b[k]
        b[i] = s / factor[0, i]


@numba.njit(**NB)
def band_matvec_add(ab, x, scale, out):
    """out += scale · A x for a symmetric lower band A."""
    bands, n = ab.shape
    for j in range(n):
        out[j] += scale * ab[0, j] * x[j]
        for k in range(1, min(bands, n - j)):
            a = scale * ab[k, j]
            out[j + k] += a * x[j]
            out[j] += a * x[j + k]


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


@numba.njit(**NB)
def element_forces(q, v, length, axial_stiffness, flow_force, geometric, gyroscopic, g, axial_force):
    """Von Kármán axial-bending coupling (geometric stiffness) and gyroscopic forces.

    Element strain ε = (u2-u1)/l + qᵀK̂_g q/(2l) and tension P = EA ε + P_flow give the
    conservative forces P K̂_g q (lateral) and the axial correction EA qᵀK̂_g q/(2l) beyond the
    linear K. Gyroscopic force Ω_e G v with the element's mean spin. ``axial_force`` receives P.
    """
    n_el = length.size
    gq = np.empty(12)
    for e in range(n_el):
        o = 6 * e
        s = 0.0
        for i in range(12):
            acc = 0.0
            for j in range(12):
                acc += geometric[e, i, j] * q[o + j]
            gq[i] = acc
            s += q[o + i] * acc
        ea = axial_stiffness[e]
        le = length[e]
        p = ea * ((q[o + 6] - q[o]) / le + 0.5 * s / le) + flow_force[e]
        axial_force[e] = p
        extra = ea * 0.5 * s / le
        g[o] -= extra
        g[o + 6] += extra
        spin = 0.5 * (v[o + 3] + v[o + 9])
        for i in range(12):
            acc = 0.0
            for j in range(12):
                acc += gyroscopic[e, i, j] * v[o + j]
            g[o + i] += p * gq[i] + spin * acc


@numba.njit(**NB)
def wall_forces(q, v, q0, clearance, radius, k_wall, c_wall, k_stick, mu_s, mu_k, f_t0, stuck0, g, f_t, stuck,
                normal):
    """Borehole contact (eq 9, force toward the axis) and elasto-plastic wall friction.

    Friction opposes the contact point's slip s = (t·Δc + R_c Δθx, Δu) over the step, with t
    the circumferential direction. A stick spring k_t carries the friction while
    |F| ≤ μ_s F_n (stuck) or μ_k F_n (after slipping); beyond it the contact slides at μ_k F_n.
    This return mapping sticks exactly, and re-sticks when the slip reverses.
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
        trial_c = f_t0[i, 0] - k_stick[i] * slip_c
        trial_a = f_t0[i, 1] - k_stick[i] * slip_a
        size = math.sqrt(trial_c * trial_c + trial_a * trial_a)
        capacity = (mu_s if stuck0[i] else mu_k) * fn
        if size <= capacity:
            fc, fa = trial_c, trial_a
            stuck[i] = 1
        else:
            scale = mu_k * fn / size
            fc, fa = trial_c * scale, trial_a * scale
            stuck[i] = 0
        f_t[i, 0] = fc
        f_t[i, 1] = fa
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
    if p[P_BIT_LAW] == BIT_RGD:
        blades = p[P_BLADES]
        surface = surface_at(phi - 2.0 * math.pi / blades, hist_phi, hist_u, meta, bit0[B_PRE_SLOPE])
        d = blades * (uu - surface)
        if d <= 0.0:
            bit[B_TORQUE] = 0.0
            bit[B_STUCK] = 0.0
            bit[B_REGIME] = REGIME_OFF_BOTTOM
            bit[B_WOB] = 0.0
            bit[B_TOB] = 0.0
            bit[B_DOC] = 0.0
            return
        w_flat = a * p[P_ELL] * p[P_SIGMA] * min(1.0, d / p[P_DF])
        w_cut = p[P_ZETA] * p[P_EPS] * a * d
        weight = w_cut + w_flat
        t_flat = 0.5 * p[P_MUB] * p[P_GAMMA] * a * w_flat
        forward = 0.5 * p[P_EPS] * a * a * d + t_flat
        backward = t_flat
    else:
        d = uu - bit0[B_ROCK]
        if d <= 0.0:
            bit[B_TORQUE] = 0.0
            bit[B_STUCK] = 0.0
            bit[B_REGIME] = REGIME_OFF_BOTTOM
            bit[B_WOB] = 0.0
            bit[B_TOB] = 0.0
            bit[B_DOC] = 0.0
            return
        weight = p[P_VW_KR] * d
        mu = p[P_VW_MUK] + (p[P_VW_MUS] - p[P_VW_MUK]) * math.exp(-abs(omega) / p[P_VW_OMS])
        forward = 0.5 * p[P_GAMMA] * a * weight * (p[P_VW_MUS] if bit0[B_STUCK] > 0.5 else mu)
        backward = forward
        d = p[P_VW_KD] * weight
    trial = bit0[B_TORQUE] + p[P_KB] * dphi
    if trial > forward:
        torque = forward
        stuck = 0.0
        regime = REGIME_CUTTING if d > p[P_DF] or p[P_BIT_LAW] != BIT_RGD else REGIME_SLIDING
    elif trial < -backward:
        torque = -backward
        stuck = 0.0
        regime = REGIME_SLIDING
    else:
        torque = trial
        stuck = 1.0
        regime = REGIME_STICK
    g[u_dof] += weight
    g[t_dof] += torque
    bit[B_TORQUE] = torque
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
def net_force(q, v, q0, dt, mass, stiffness, damping, constant_force, fixed, length, axial_stiffness, flow_force,
              geometric, gyroscopic, clearance, radius, k_wall, c_wall, k_stick, bit_dof, p, cmd, f_t0, stuck0, bit0,
              drive0, hist_phi, hist_u, meta, g, f_t, stuck, normal, bit, drive, axial_force):
    """g(q, v) = K q + C v + f_nl(q, v) - f_ext: everything but inertia, for the given trial."""
    for i in range(g.size):
        g[i] = -constant_force[i]
    band_matvec_add(stiffness, q, 1.0, g)
    band_matvec_add(damping, v, 1.0, g)
    element_forces(q, v, length, axial_stiffness, flow_force, geometric, gyroscopic, g, axial_force)
    wall_forces(q, v, q0, clearance, radius, k_wall, c_wall, k_stick, p[P_MU_S], p[P_MU_K], f_t0, stuck0, g, f_t,
                stuck, normal)
    bit_forces(q, v, q0, bit_dof, p, bit0, hist_phi, hist_u, meta, g, bit)
    drive_forces(v, dt, p, cmd, drive0, g, drive)
    for i in range(g.size):
        if fixed[i]:
            g[i] = 0.0


# ===========================================================================================
# HHT-α step


@numba.njit(**NB)
def hht_step(dt, alpha, beta, gamma, tol, max_iter, factor, q, v, a, g_prev, mass, stiffness, damping, constant_force,
             fixed, length, axial_stiffness, flow_force, geometric, gyroscopic, clearance, radius, k_wall, c_wall,
             k_stick, bit_dof, p, cmd, f_t0, stuck0, bit0, drive0, hist_phi, hist_u, meta, q1, v1, a1, g1, f_t, stuck,
             normal, bit, drive, axial_force, residual, force_scale):
    """One HHT-α step by modified Newton with the pre-factorised effective matrix.

    Solves M a₁ + (1+α) g(q₁, v₁) - α g₀ = 0 with Newmark's q₁, v₁ in terms of a₁. Returns
    (iterations, relative residual); iterations > max_iter means not converged and the caller
    refactorises (or reduces the step). Inputs q, v, a, g_prev are the committed state and are
    not modified; the trial state goes to q1, v1, a1, g1 and the *_trial outputs.
    """
    n = q.size
    c0 = 1.0 / (beta * dt * dt)
    c1 = gamma / (beta * dt)
    for i in range(n):
        # predictor: a₁ = 0 guess is poor for stick-slip; keep the previous acceleration
        a1[i] = a[i]
        q1[i] = q[i] + dt * v[i] + dt * dt * ((0.5 - beta) * a[i] + beta * a1[i])
        v1[i] = v[i] + dt * ((1.0 - gamma) * a[i] + gamma * a1[i])
        if fixed[i]:
            q1[i] = 0.0
            v1[i] = 0.0
            a1[i] = 0.0
    relative = 0.0
    for it in range(1, max_iter + 1):
        net_force(q1, v1, q, dt, mass, stiffness, damping, constant_force, fixed, length, axial_stiffness, flow_force,
                  geometric, gyroscopic, clearance, radius, k_wall, c_wall, k_stick, bit_dof, p, cmd, f_t0, stuck0,
                  bit0, drive0, hist_phi, hist_u, meta, g1, f_t, stuck, normal, bit, drive, axial_force)
        for i in range(n):
            residual[i] = (1.0 + alpha) * g1[i] - alpha * g_prev[i]
        band_matvec_add(mass, a1, 1.0, residual)
        worst = 0.0
        for i in range(n):
            if fixed[i]:
                residual[i] = 0.0
            elif abs(residual[i]) > worst:
                worst = abs(residual[i])
        relative = worst / force_scale
        if relative <= tol:
            return it, relative
        band_cholesky_solve(factor, residual)
        for i in range(n):
            dq = -residual[i]
            if fixed[i]:
                dq = 0.0
            q1[i] += dq
            v1[i] += c1 * dq
            a1[i] += c0 * dq
    return max_iter + 1, relative


@numba.njit(**NB)
def tangent_diagonal(q, dt, clearance, radius, k_wall, c_wall, k_stick, bit_dof, p, cmd, c1, alpha, out):
    """Diagonal of the nonlinear tangent at ``q``: contact, stick springs, bit, drive loop.

    Added to the constant effective matrix when it is factorised; the modified Newton iteration
    only needs it to be close, and an over-stiff guess still converges.
    """
    for i in range(out.size):
        out[i] = 0.0
    scale = 1.0 + alpha
    for i in range(clearance.size):
        o = 6 * i
        r = math.sqrt(q[o + 1] ** 2 + q[o + 2] ** 2)
        if r > clearance[i]:
            out[o + 1] += scale * (k_wall[i] + c1 * c_wall[i])
            out[o + 2] += scale * (k_wall[i] + c1 * c_wall[i])
            out[o] += scale * k_stick[i]
            out[o + 3] += scale * k_stick[i] * radius[i] ** 2
    if p[P_BIT_LAW] == BIT_RGD:
        out[bit_dof] += scale * p[P_BLADES] * p[P_ZETA] * p[P_EPS] * p[P_RADIUS]
    else:
        out[bit_dof] += scale * p[P_VW_KR]
    out[bit_dof + 3] += scale * p[P_KB]
    if cmd[C_MODE] == 0.0:
        # T = K_p e + K_i (z + dt e), e = ω_cmd - ω₁, ∂ω₁/∂q₁ = c1
        out[3] += scale * (p[P_KP] + p[P_KI] * dt) * c1
