"""Numba kernels of the physics: the nonlinear forces of one trial state, and their tangent.

Every kernel adds its contribution to ``g`` = internal - external force (N, or N·m on the
rotations), the sign convention of the residual M a + g = 0. The callers own all arrays; a
kernel reads the committed state and writes only the trial it is given. Arguments travel in
the bundles of :mod:`drill_sim.physics.bundles`; DOFs are named by :mod:`drill_sim.physics.dofs`.
The equations, their units and sources are in docs/model.md; each kernel's docstring gives
the one it implements.
"""

from __future__ import annotations

import math

from drill_sim._jit import inline_kernel, kernel
import numpy as np

from drill_sim.linalg._kernels import block_matvec_add
from drill_sim.physics.bundles import (
    B_DOC, B_PRE_SLOPE, B_REGIME, B_ROCK, B_STUCK, B_TOB, B_TORQUE, B_WOB, BIT_RGD, C_HOOK, C_MODE, C_SPEED, C_TORQUE,
    D_INTEGRAL, D_MOTOR, HIST_COUNT, HIST_START, MODE_SPEED, MUD_BINGHAM, MUD_NEWTONIAN, MUD_NONE,
)
from drill_sim.physics.dofs import N_DOF, TX, TY, TZ, U, V, W


# BitRegime values (drill_sim.outputs.BitRegime)
REGIME_OFF_BOTTOM = 0
REGIME_CUTTING = 1
REGIME_STICK = 2
REGIME_SLIDING = 3


# ===========================================================================================
# Rock surface history for the RGD depth of cut


@kernel
def surface_at(phi, surface, pre_slope):
    """Rock surface U(Φ) [m] the blades left at bit angle ``phi`` [rad], by linear interpolation.

    The history is monotone in angle. Before the oldest sample, the pre-history of steady
    drilling at the initial depth of cut is used: U = U_oldest + slope·(Φ - Φ_oldest).
    """
    angle, position, meta = surface.angle, surface.position, surface.meta
    size = angle.size
    start, count = meta[HIST_START], meta[HIST_COUNT]
    if phi <= angle[start]:
        return position[start] + pre_slope * (phi - angle[start])
    last = (start + count - 1) % size
    if phi >= angle[last]:
        return position[last]
    lo, hi = 0, count - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if angle[(start + mid) % size] <= phi:
            lo = mid
        else:
            hi = mid
    i0, i1 = (start + lo) % size, (start + hi) % size
    if not angle[i1] > angle[i0]:  # one sample, or a NaN angle from a diverged trial
        return position[i0]
    w = (phi - angle[i0]) / (angle[i1] - angle[i0])
    return position[i0] + w * (position[i1] - position[i0])


@kernel
def surface_push(phi, u, surface, min_step):
    """Append the sample (Φ, U) once the bit has turned ``min_step`` [rad] past the newest one."""
    angle, position, meta = surface.angle, surface.position, surface.meta
    size = angle.size
    start, count = meta[HIST_START], meta[HIST_COUNT]
    if phi < angle[(start + count - 1) % size] + min_step:
        return
    if count < size:
        idx = (start + count) % size
        meta[HIST_COUNT] = count + 1
    else:
        idx = start
        meta[HIST_START] = (start + 1) % size
    angle[idx] = phi
    position[idx] = u


# ===========================================================================================
# Nonlinear forces


_XY = (V, TZ, N_DOF + V, N_DOF + TZ)  # element DOFs of the x-y bending plane (v1, θz1, v2, θz2)
_XZ = (W, TY, N_DOF + W, N_DOF + TY)  # element DOFs of the x-z bending plane (w1, θy1, w2, θy2)


@kernel
def geometric_product(l, a0, a1, a2, a3, out):
    """out = K̂_g a for one bending plane: K̂_g = ∫N'ᵀN' dx of the cubic Hermite shape functions.

    K̂_g = 1/(30 l) [[36, 3l, -36, 3l], [3l, 4l², -3l, -l²], [-36, -3l, 36, -3l], [3l, -l², -3l, 4l²]]
    (Przemieniecki 1968, the geometric stiffness per unit tension; its Python twin is
    ``elements.planar_geometric_stiffness``, and a test holds the two equal). ``l`` [m].
    """
    c = 1.0 / (30.0 * l)
    out[0] = c * (36.0 * a0 + 3.0 * l * a1 - 36.0 * a2 + 3.0 * l * a3)
    out[1] = c * (3.0 * l * a0 + 4.0 * l * l * a1 - 3.0 * l * a2 - l * l * a3)
    out[2] = -out[0]
    out[3] = c * (3.0 * l * a0 - l * l * a1 - 3.0 * l * a2 + 4.0 * l * l * a3)


@kernel
def element_forces(q, v, string, g, axial_force):
    """Von Kármán axial-bending coupling (geometric stiffness) and gyroscopic forces.

    Element strain ε = (u₂-u₁)/l + qᵀK̂_g q/(2l) and effective tension P = EA ε + P_flow [N]
    give the conservative forces P K̂_g q (lateral) and the axial correction EA qᵀK̂_g q/(2l)
    beyond the linear K. The gyroscopic force is Ω_e G v with the element's mean spin Ω_e
    [rad/s] and G[x-z, x-y] = -F R, G[x-y, x-z] = R F, R = ρI_p ∫ψᵀψ dx and
    F = diag(1, -1, 1, -1) (elements.gyroscopic_matrix; paper eqs 5b-7, read as the
    gyroscopic coupling of a spinning shaft). ``axial_force`` receives P per element.
    """
    # arrays are taken out of the bundle once: an access inside the loop would cost a
    # reference-count update per iteration
    lengths, axial_stiffness, flow_force, spin_inertia = (string.element_length, string.axial_stiffness,
                                                          string.flow_force, string.spin_inertia)
    gy = np.empty(4)
    gz = np.empty(4)
    for e in range(lengths.size):
        o, o2 = N_DOF * e, N_DOF * (e + 1)
        le = lengths[e]
        # x-y plane (v, θz); x-z plane in the flipped variables (w, -θy)
        v1, t1, v2, t2 = q[o + V], q[o + TZ], q[o2 + V], q[o2 + TZ]
        w1, s1, w2, s2 = q[o + W], -q[o + TY], q[o2 + W], -q[o2 + TY]
        geometric_product(le, v1, t1, v2, t2, gy)
        geometric_product(le, w1, s1, w2, s2, gz)
        quad = v1 * gy[0] + t1 * gy[1] + v2 * gy[2] + t2 * gy[3] + w1 * gz[0] + s1 * gz[1] + w2 * gz[2] + s2 * gz[3]
        ea = axial_stiffness[e]
        p = ea * ((q[o2 + U] - q[o + U]) / le + 0.5 * quad / le) + flow_force[e]
        axial_force[e] = p
        extra = ea * 0.5 * quad / le
        g[o + U] -= extra
        g[o2 + U] += extra
        g[o + V] += p * gy[0]
        g[o + TZ] += p * gy[1]
        g[o2 + V] += p * gy[2]
        g[o2 + TZ] += p * gy[3]
        g[o + W] += p * gz[0]
        g[o + TY] -= p * gz[1]
        g[o2 + W] += p * gz[2]
        g[o2 + TY] -= p * gz[3]
        spin = 0.5 * (v[o + TX] + v[o2 + TX])
        if spin == 0.0:
            continue
        r = spin_inertia[e]
        vy0, vy1, vy2, vy3 = v[o + V], v[o + TZ], v[o2 + V], v[o2 + TZ]
        # F·v_xz with v_xz = (ẇ1, θ̇y1, ẇ2, θ̇y2)
        fz0, fz1, fz2, fz3 = v[o + W], -v[o + TY], v[o2 + W], -v[o2 + TY]
        for i in range(4):
            ry = r[i, 0] * vy0 + r[i, 1] * vy1 + r[i, 2] * vy2 + r[i, 3] * vy3
            rz = r[i, 0] * fz0 + r[i, 1] * fz1 + r[i, 2] * fz2 + r[i, 3] * fz3
            sign = 1.0 if i % 2 == 0 else -1.0
            # rows of the x-z dofs: -F R v_xy; rows of the x-y dofs: R F v_xz
            g[o + _XZ[i]] -= spin * sign * ry
            g[o + _XY[i]] += spin * rz


@inline_kernel
def hermite(xi, length):
    """Cubic Hermite shape functions at ξ in [0, 1] of an element of ``length`` [m].

    w(ξ) = N₁ w_a + N₂ θ_a + N₃ w_b + N₄ θ_b with θ = dw/dx: N₂ and N₄ carry the length, so
    they are [m] and the rotations [rad]. At ξ = 0 and 1 they pick the node exactly.
    """
    xi2 = xi * xi
    xi3 = xi2 * xi
    return 1.0 - 3.0 * xi2 + 2.0 * xi3, length * (xi - 2.0 * xi2 + xi3), 3.0 * xi2 - 2.0 * xi3, length * (xi3 - xi2)


@inline_kernel
def wall_contact(i, y, z, rate_y, rate_z, slip_y, slip_z, slip_tx, slip_u, rate_tx, rate_u, string, contact,
                 committed, trial):
    """Normal force and friction of wall contact point ``i`` at lateral position (y, z) [m].

    Contact (paper eq 9, toward the hole axis): F_n = k_im (r - δ) + c_im ṙ ≥ 0 [N] on
    r = sqrt(y² + z²) > δ. Friction (eqs 10-11, read as in docs/model.md) opposes the contact
    point's slip s = (t·Δc + R_c Δθx, Δu) over the step (``slip_*``: the point's displacement
    since the committed state), t the circumferential direction. A stick spring k_t carries the
    friction while |F| ≤ μ_s F_n (stuck) or μ(v) F_n (after slipping); beyond it the contact
    slides at μ(v) F_n. μ(v) = μ_k + (μ_s - μ_k) exp(-|v|/v_s), v the slip speed of the contact
    point, is the Stribeck curve of lubricated steel on rock (Stribeck 1902; the exponential
    form of Armstrong-Hélouvry 1994; Brett 1992 and Navarro-López & Cortés 2007 for drillstrings):
    its falling branch is a negative damping that feeds stick-slip at low speed and fades at
    high speed; v_s = 0 (``contact.stribeck_speed``) is μ_k at once, the original model.
    This return mapping sticks exactly and re-sticks when the slip reverses.
    A stuck contact also carries the damping c_t ṡ (critical for the point's torsion), so the
    stick spring, a regularisation, does not ring; only the elastic part is history
    (``trial.wall_force``). Writes the point's trial state; returns the force on the pipe as
    (F_n n_y, F_n n_z, F_c t_y, F_c t_z, R_c F_c, F_a): normal and friction parts apart, the
    friction ones to be subtracted.
    """
    f_t0, stuck0 = committed.wall_force, committed.wall_stuck
    f_t, stuck, normal = trial.wall_force, trial.wall_stuck, trial.normal
    r = math.sqrt(y * y + z * z)
    pen = r - string.clearance[i]
    if pen <= 0.0 or r == 0.0:
        normal[i] = 0.0
        f_t[i, 0] = 0.0
        f_t[i, 1] = 0.0
        stuck[i] = 0
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    ny, nz = y / r, z / r
    ty, tz = -nz, ny
    fn = string.wall_stiffness[i] * pen + string.wall_damping[i] * (ny * rate_y + nz * rate_z)
    if fn < 0.0:
        fn = 0.0
    normal[i] = fn
    arm = string.contact_radius[i]
    slip_c = ty * slip_y + tz * slip_z + arm * slip_tx
    rate_c = ty * rate_y + tz * rate_z + arm * rate_tx
    k_t, c_t = string.stick_stiffness[i], string.stick_damping[i]
    elastic_c = f_t0[i, 0] - k_t * slip_c
    elastic_a = f_t0[i, 1] - k_t * slip_u
    trial_c = elastic_c - c_t * rate_c
    trial_a = elastic_a - c_t * rate_u
    size = math.sqrt(trial_c * trial_c + trial_a * trial_a)
    sliding = contact.mu_k
    if contact.stribeck_speed > 0.0:  # the Stribeck curve: friction falls with slip speed toward μ_k
        speed = math.sqrt(rate_c * rate_c + rate_u * rate_u)
        sliding += (contact.mu_s - contact.mu_k) * math.exp(-speed / contact.stribeck_speed)
    capacity = (contact.mu_s if stuck0[i] else sliding) * fn
    if size <= capacity:
        fc, fa = trial_c, trial_a
        f_t[i, 0] = elastic_c
        f_t[i, 1] = elastic_a
        stuck[i] = 1
    else:
        scale = sliding * fn / size
        fc, fa = trial_c * scale, trial_a * scale
        f_t[i, 0] = fc
        f_t[i, 1] = fa
        stuck[i] = 0
    # friction acts on the pipe at the contact point: lateral along t, torque R_c F_c, axial
    return fn * ny, fn * nz, fc * ty, fc * tz, arm * fc, fa


@kernel
def wall_forces(q, v, string, contact, committed, trial):
    """Borehole contact and wall friction (:func:`wall_contact`) at every contact point.

    At a node the point's motion is the node's. Inside an element (ξ, docs/model.md) it is the
    element's interpolation: Hermite cubic in v (with θz = dv/dx) and w (θy = -dw/dx), linear
    in u and θx; the point's force goes to the element's DOFs through the same shape functions
    (consistent loads: the virtual work of the point force).
    """
    q0, g = committed.q, trial.g
    n_nodes = q.size // N_DOF
    for i in range(n_nodes):
        o = N_DOF * i
        ny_f, nz_f, cy_f, cz_f, torque, axial = wall_contact(
            i, q[o + V], q[o + W], v[o + V], v[o + W], q[o + V] - q0[o + V], q[o + W] - q0[o + W],
            q[o + TX] - q0[o + TX], q[o + U] - q0[o + U], v[o + TX], v[o + U], string, contact, committed, trial)
        g[o + V] += ny_f
        g[o + W] += nz_f
        g[o + V] -= cy_f
        g[o + W] -= cz_f
        g[o + TX] -= torque
        g[o + U] -= axial
    elements, xis, lengths = string.point_element, string.point_xi, string.element_length
    for p in range(elements.size):
        a = N_DOF * elements[p]
        b = a + N_DOF
        xi = xis[p]
        h1, h2, h3, h4 = hermite(xi, lengths[elements[p]])
        l1 = 1.0 - xi
        y = h1 * q[a + V] + h2 * q[a + TZ] + h3 * q[b + V] + h4 * q[b + TZ]
        z = h1 * q[a + W] - h2 * q[a + TY] + h3 * q[b + W] - h4 * q[b + TY]
        rate_y = h1 * v[a + V] + h2 * v[a + TZ] + h3 * v[b + V] + h4 * v[b + TZ]
        rate_z = h1 * v[a + W] - h2 * v[a + TY] + h3 * v[b + W] - h4 * v[b + TY]
        slip_y = y - (h1 * q0[a + V] + h2 * q0[a + TZ] + h3 * q0[b + V] + h4 * q0[b + TZ])
        slip_z = z - (h1 * q0[a + W] - h2 * q0[a + TY] + h3 * q0[b + W] - h4 * q0[b + TY])
        slip_tx = l1 * (q[a + TX] - q0[a + TX]) + xi * (q[b + TX] - q0[b + TX])
        slip_u = l1 * (q[a + U] - q0[a + U]) + xi * (q[b + U] - q0[b + U])
        rate_tx = l1 * v[a + TX] + xi * v[b + TX]
        rate_u = l1 * v[a + U] + xi * v[b + U]
        ny_f, nz_f, cy_f, cz_f, torque, axial = wall_contact(
            n_nodes + p, y, z, rate_y, rate_z, slip_y, slip_z, slip_tx, slip_u, rate_tx, rate_u, string, contact,
            committed, trial)
        fy, fz = ny_f - cy_f, nz_f - cz_f
        g[a + V] += h1 * fy
        g[a + TZ] += h2 * fy
        g[b + V] += h3 * fy
        g[b + TZ] += h4 * fy
        g[a + W] += h1 * fz
        g[a + TY] -= h2 * fz
        g[b + W] += h3 * fz
        g[b + TY] -= h4 * fz
        g[a + TX] -= l1 * torque
        g[b + TX] -= xi * torque
        g[a + U] -= l1 * axial
        g[b + U] -= xi * axial


@kernel
def bit_forces(q, v, string, params, committed, surface, trial):
    """Bit-rock forces on the bit node: weight on bit W [N] on u, torque on bit T [N·m] on θx.

    RGD (paper eqs 12-16; Richard, Germay & Detournay 2007): depth of cut per revolution
    d = n_b (U - U_surface(Φ - 2π/n_b)) [m]; W = ζεad + aℓσ·min(1, d/d_f) and a torque capacity
    ½εa²d + ½μγa·W_f while d > 0; nothing off bottom. Velocity weakening: W = k_r max(0, U - U_rock),
    capacity ½γa W μ(Ω), μ(Ω) = μ_k + (μ_s - μ_k) exp(-|Ω|/ω_s). In both, an elasto-plastic stick
    spring k_b (critically damped) holds the bit below capacity — the set-valued stick regime made
    single-valued, with an angle error T/k_b that a test bounds — and the bit slides at capacity
    beyond it.
    """
    bit_p, rock, vw = params.bit, params.rock, params.weakening
    bit0, bit, g = committed.bit, trial.bit, trial.g
    u_dof = string.bit_dof
    t_dof = u_dof + TX
    uu, phi, omega = q[u_dof], q[t_dof], v[t_dof]
    dphi = phi - committed.q[t_dof]
    a = bit_p.radius
    rgd = bit_p.law == BIT_RGD
    if rgd:  # engagement: depth of cut per revolution below the surface the last blade left
        engagement = bit_p.blades * (uu - surface_at(phi - 2.0 * math.pi / bit_p.blades, surface, bit0[B_PRE_SLOPE]))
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
        w_flat = a * rock.wear_flat_length * rock.sigma * min(1.0, d / rock.ramp_depth)
        w_cut = rock.zeta * rock.eps * a * d
        weight = w_cut + w_flat
        t_flat = 0.5 * rock.mu * rock.gamma * a * w_flat
        forward = 0.5 * rock.eps * a * a * d + t_flat
        backward = t_flat
    else:
        weight = vw.rock_stiffness * engagement
        mu = vw.mu_k + (vw.mu_s - vw.mu_k) * math.exp(-abs(omega) / vw.stribeck_speed)
        forward = 0.5 * rock.gamma * a * weight * (vw.mu_s if bit0[B_STUCK] > 0.5 else mu)
        backward = forward
        d = vw.drillability * weight
    elastic = bit0[B_TORQUE] + bit_p.stick_stiffness * dphi
    trial_torque = elastic + bit_p.stick_damping * omega
    if trial_torque > forward:
        torque = elastic = forward
        stuck = 0.0
        regime = REGIME_CUTTING if d > rock.ramp_depth or not rgd else REGIME_SLIDING
    elif trial_torque < -backward:
        torque = elastic = -backward
        stuck = 0.0
        regime = REGIME_SLIDING
    else:
        torque = trial_torque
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


@kernel
def drive_forces(v, dt, params, cmd, committed, trial):
    """Top-drive motor torque on θx of the top node, and the hook-side axial force on its u.

    Speed mode: PI loop T = K_p e + K_i ∫e dt [N·m] on e = ω_cmd - ω_td [rad/s], saturated at
    ±T_max with conditional integration (the integral freezes while saturated: anti-windup, as
    VFDs do; ``controllers.pi.PI`` is its Python twin, held equal by a test). Torque mode: the
    command, clamped to ±T_max. Axially the lumped vertical string pushes with W_v - HL [N].
    """
    drive = params.drive
    integral0 = committed.drive[D_INTEGRAL]
    if cmd[C_MODE] == MODE_SPEED:
        error = cmd[C_SPEED] - v[TX]
        integral = integral0 + dt * error
        torque = drive.kp * error + drive.ki * integral
        if torque > drive.max_torque:
            torque = drive.max_torque
            integral = integral0
        elif torque < -drive.max_torque:
            torque = -drive.max_torque
            integral = integral0
    else:
        integral = integral0
        torque = min(max(cmd[C_TORQUE], -drive.max_torque), drive.max_torque)
    trial.drive[D_INTEGRAL] = integral
    trial.drive[D_MOTOR] = torque
    trial.g[TX] -= torque
    trial.g[U] -= drive.vertical_weight - cmd[C_HOOK]


# ===========================================================================================
# Viscous mud torque and drag on the moving pipe (annular Couette flow)


# the root of x - 1 - ln x = s²/2 as x - 1 = Σ aⱼ sʲ, j = 1..11 (_bingham_torque)
_A = (1.0, 1.0 / 3.0, 1.0 / 36.0, -1.0 / 270.0, 1.0 / 4320.0, 1.0 / 17010.0, -139.0 / 5443200.0, 1.0 / 204120.0,
      -571.0 / 2351462400.0, -281.0 / 1515591000.0, 163879.0 / 2172751257600.0)
# |a₁₂| s¹² < 1e-13, a₁₂ = -5221/354648294000 the first term left out: where the series is the root
_PLUG_SERIES_LIMIT = (1e-13 * 354648294000.0 / 5221.0) ** (1.0 / 12.0)


@kernel
def _bingham_torque(speed, node, mud):
    """Torque per metre t [N·m/m] and dt/dΩ of a Bingham fluid sheared by a pipe turning at ``speed`` ≥ 0.

    Concentric Couette flow (Bird, Stewart & Lightfoot, ex. 3.6; Buckingham-Reiner for the
    rotational case): τ(r) = t/(2π r²) and τ = τ_y + μ_p γ̇ where τ > τ_y. While the yield
    radius r_y = R sqrt(x) lies inside the hole, x = t/(2π τ_y R²) solves
    x - 1 - ln x = T = 2 μ_p Ω / τ_y; beyond it the whole gap flows and
    t = 4π(μ_p Ω + τ_y ln(R_h/R)) / (R⁻² - R_h⁻²) (the factors: :func:`~drill_sim.physics.bundles.mud_parameters`).

    The root is its series in s = sqrt(2T), x = 1 + Σ aⱼ sʲ (j = 1..11; the inverse of
    x - 1 - ln x = (x-1)²/2 - (x-1)³/3 + ..., the branch point expansion of Lambert's W₋₁,
    reverted in exact fractions): its error, about |a₁₂| s¹² = 1.5e-8 s¹², is below 1e-13 for
    s < 0.37, which covers the speeds a string turns at (s = 0.19 at 3 rad/s in 7 Pa, 20 cP mud),
    so no logarithm is taken there. Beyond, Newton from that start (or from 1 + T + s, above the
    root, where the series is no start) until the error a step leaves, δ² f''/(2f') = δ²/(2x(x-1)),
    is below 1e-13 x. The torque is within 1e-13 of the exact one (test/physics/test_mud.py holds
    it to 1e-12 against the root to 50 digits).
    """
    if speed >= mud.full_shear_speed[node]:  # the whole annulus is sheared
        c = mud.torque_coefficient[node]
        return c * speed + mud.full_yield_torque[node], c
    rate = mud.plug_rate  # τ_y > 0 here: with τ_y = 0 the whole gap always flows
    target = rate * speed
    s = math.sqrt(2.0 * target)
    s2 = s * s
    s4 = s2 * s2
    # Estrin's scheme: pairs of terms side by side, a shorter chain of dependent multiplications than Horner's
    x = 1.0 + s * ((_A[0] + s * _A[1]) + s2 * (_A[2] + s * _A[3]) + s4 * ((_A[4] + s * _A[5]) + s2 * (_A[6] + s * _A[7]))
                   + s4 * s4 * (_A[8] + s * _A[9] + s2 * _A[10]))
    if s > _PLUG_SERIES_LIMIT:
        above = 1.0 + target + s
        if not 1.0 < x < above:
            x = above
        for _ in range(50):  # Newton on a convex increasing function: from below it steps above, then descends
            step = (x - 1.0 - math.log(x) - target) / (1.0 - 1.0 / x)
            x -= step
            if step * step <= 2e-13 * x * x * (x - 1.0):
                break
    plug = mud.plug_torque[node]
    return plug * x, plug * rate / max(1.0 - 1.0 / x, 1e-300)


@inline_kernel
def couette_flow(omega, node, mud):
    """Mud on the pipe at ``node`` turning at Ω: torque per metre t(Ω) [N·m/m], dt/dΩ, axial drag c_a [N·s/m²].

    t has the sign of Ω (it resists the spin); c_a is the drag per metre and per m/s of axial
    pipe velocity. Exact concentric Couette solutions (:func:`~drill_sim.physics.bundles.mud_parameters`
    lists them; Bingham: :func:`_bingham_torque`). The yield stress makes t(0⁺) = 2π τ_y R²
    set-valued at rest, and the power law's slope is infinite there for n < 1: both are
    regularised by a linear ramp over |Ω| < Ω_y (``mud.yield_speed``), the same device as the
    stick springs of friction.

    The axial drag is that of axial annular Couette flow of a Newtonian fluid, F = 2π μ u̇ / ln(R_h/R)
    per metre (exact). For the non-Newtonian laws μ is the apparent viscosity τ_w/γ̇_w at the
    pipe wall of the rotational flow at Ω (the rotation dominates the shear of a turning string;
    at rest the plastic viscosity, resp. the power law at Ω_y) — an approximation, stated in
    docs/model.md.
    """
    drag = mud.drag_coefficient[node]
    if mud.rheology == MUD_NEWTONIAN:
        c = mud.torque_coefficient[node]
        return c * omega, c, drag
    speed = abs(omega)
    sign = 1.0 if omega >= 0.0 else -1.0
    ramp = speed < mud.yield_speed
    at = mud.yield_speed if ramp else speed
    if mud.rheology == MUD_BINGHAM:
        torque, slope = _bingham_torque(at, node, mud)
    else:  # MUD_POWER_LAW: one power for the torque (Ωⁿ) and the apparent viscosity (Ωⁿ⁻¹)
        n = mud.flow_index
        power = at ** (n - 1.0)
        torque = mud.torque_coefficient[node] * power * at
        slope = n * torque / at
        drag *= power
    if ramp:
        return sign * torque * speed / mud.yield_speed, torque / mud.yield_speed, drag
    return sign * torque, slope, drag


@kernel
def mud_forces(v, string, mud, g):
    """Viscous mud torque on θx and axial drag on u of every node: t(Ω_i) L_i and c_a u̇_i L_i."""
    if mud.rheology == MUD_NONE:
        return
    lengths = string.tributary
    for i in range(lengths.size):
        o = N_DOF * i
        torque, _, drag = couette_flow(v[o + TX], i, mud)
        g[o + TX] += torque * lengths[i]
        g[o + U] += drag * v[o + U] * lengths[i]


@kernel
def mud_tangent(v, c1, scale, string, mud, out):
    """What the mud adds to the tangent diagonal: (1+α) c₁ (dt/dΩ, c_a) L_i on θx and u."""
    if mud.rheology == MUD_NONE:
        return
    lengths = string.tributary
    for i in range(lengths.size):
        o = N_DOF * i
        _, slope, drag = couette_flow(v[o + TX], i, mud)
        out[o + TX] += scale * c1 * slope * lengths[i]
        out[o + U] += scale * c1 * drag * lengths[i]


@kernel
def nonlinear_force(q, v, dt, string, params, cmd, committed, surface, trial):
    """trial.g = f_nl(q, v) - f_ext: every force but inertia and the linear K q + C v.

    Writes the trial's contact, friction, bit and drive state beside ``trial.g``; reads the
    committed state (the friction history) from ``committed``.
    """
    g, constant_force = trial.g, string.constant_force
    for i in range(g.size):
        g[i] = -constant_force[i]
    element_forces(q, v, string, g, trial.axial_force)
    wall_forces(q, v, string, params.contact, committed, trial)
    bit_forces(q, v, string, params, committed, surface, trial)
    drive_forces(v, dt, params, cmd, committed, trial)
    mud_forces(v, string, params.mud, g)


@kernel
def net_force(q, v, dt, matrices, string, params, cmd, committed, surface, trial):
    """trial.g = K q + C v + f_nl(q, v) - f_ext: everything but inertia, zero on fixed DOFs.

    ``matrices`` holds K and C (and M) as (diagonal, neighbour) node blocks (banded.to_blocks).
    """
    nonlinear_force(q, v, dt, string, params, cmd, committed, surface, trial)
    g, fixed = trial.g, string.fixed
    block_matvec_add(matrices.stiffness[0], matrices.stiffness[1], q, 1.0, g)
    block_matvec_add(matrices.damping[0], matrices.damping[1], v, 1.0, g)
    for i in range(g.size):
        if fixed[i]:
            g[i] = 0.0


@inline_kernel
def friction_stiffness(k_t, c_t, stuck, force_c, force_a, rate_c, rate_u, dt, c1):
    """Tangent of a contact point's friction in its circumferential and axial slip [N/m].

    The return mapping of :func:`wall_contact` differentiated; ``k_t``, ``c_t``: the point's stick
    spring and damper, ``force_*``: its friction force now [N], ``rate_*``: its slip rates [m/s].
    Stuck, the force is the trial f = f₀ - k_t s - c_t ṡ: stiffness k = k_t + c₁ c_t both ways.
    Sliding, it is the trial scaled back to capacity, F = μ F_n f/|f|, whose derivative
    (μ F_n/|f|) k (I - d dᵀ), d = F/|F|, the radial return of plasticity (Simo & Hughes 1998,
    ch. 2), keeps the part across the slip: a contact sliding round the hole still holds the
    pipe axially with nearly the full stick spring while |f| is barely above capacity, as it is
    in every slow slip. The Stribeck slope dμ/dv along d is left out (c₁ (μ_s - μ_k)/v_s F_n is
    under 1 % of the matrix on the default rig). |f| is not kept; in steady sliding at slip
    speed v it is μ F_n + (k_t Δt + c_t) v, which the ratio uses. Scalars only: helpers that
    take the bundles cost ~150 ns a call here (measured), ten times their arithmetic.
    """
    k = k_t + c1 * c_t
    if stuck:
        return k, k
    capacity = math.sqrt(force_c * force_c + force_a * force_a)
    if capacity == 0.0:
        return 0.0, 0.0
    ratio = capacity / (capacity + (k_t * dt + c_t) * math.sqrt(rate_c * rate_c + rate_u * rate_u))
    d_c, d_a = force_c / capacity, force_a / capacity
    return k * ratio * (1.0 - d_c * d_c), k * ratio * (1.0 - d_a * d_a)


@inline_kernel
def node_friction_stiffness(i, q, v, dt, c1, string, state):
    """The wall friction's tangent at node ``i`` in ``state``: (r, n_y, n_z, k_c, k_a).

    r is the node's radial position, n = (n_y, n_z) its direction; k_c and k_a are the friction
    stiffness along the circumferential slip c = t·(v, w) + R_c θx and the axial one
    (:func:`friction_stiffness`), both 0 off the wall. :func:`tangent_diagonal` puts k_c c cᵀ
    into the factor; :func:`drill_sim.stepping._kernels.update_for_switches` updates the factor by it.
    """
    o = N_DOF * i
    r = math.sqrt(q[o + V] ** 2 + q[o + W] ** 2)
    if r <= string.clearance[i]:
        return r, 0.0, 0.0, 0.0, 0.0
    ny, nz = q[o + V] / r, q[o + W] / r
    rate_c = -nz * v[o + V] + ny * v[o + W] + string.contact_radius[i] * v[o + TX]
    circumferential, axial = friction_stiffness(string.stick_stiffness[i], string.stick_damping[i],
                                                state.wall_stuck[i], state.wall_force[i, 0], state.wall_force[i, 1],
                                                rate_c, v[o + U], dt, c1)
    return r, ny, nz, circumferential, axial


@kernel
def tangent_diagonal(q, dt, c1, alpha, string, params, cmd, state, out, roll_coupling):
    """Diagonal of the nonlinear tangent ∂g/∂q₁ in ``state`` (contact, stick, bit, drive, mud).

    Contact: the diagonal of k n nᵀ + (F_n/r)(I - n nᵀ) [N/m] (normal spring; the hoop stiffness
    of a pipe moved along the round wall), and the friction's k_c c cᵀ (:func:`friction_stiffness`)
    on the point's circumferential slip c = t·(v, w) + R_c θx, t = (-n_z, n_y): its diagonal, and
    in ``roll_coupling[node]`` its off-diagonal ∂g_w/∂θx = ∂g_θx/∂w = k_c n_y R_c, the rolling
    constraint of a held contact, which the decoupled factor keeps (banded.decoupled_order; the
    v-θx part, ∝ n_z, is left out: a pipe lying on the low side has n_z ≈ 0). The bit: cutting
    stiffness n_b ζ ε a (and the wear-flat ramp while it builds), its stick spring while stuck. The drive's PI loop. All scaled
    by (1+α) and with velocity terms through ∂v₁/∂q₁ = c₁ [1/s]. The modified Newton iteration
    only needs this close; the factor is renewed when steps stall.
    """
    for i in range(out.size):
        out[i] = 0.0
    for i in range(roll_coupling.size):
        roll_coupling[i] = 0.0
    scale = 1.0 + alpha
    clearance, arms, normal = string.clearance, string.contact_radius, state.normal
    k_wall, c_wall = string.wall_stiffness, string.wall_damping
    for i in range(q.size // N_DOF):  # the nodes; points inside elements: contact_point_coefficients
        o = N_DOF * i
        r, ny, nz, circumferential, axial = node_friction_stiffness(i, q, state.v, dt, c1, string, state)
        if r > clearance[i]:
            normal_stiffness = k_wall[i] + c1 * c_wall[i]
            hoop = normal[i] / r
            out[o + V] += scale * (normal_stiffness * ny * ny + hoop * nz * nz)
            out[o + W] += scale * (normal_stiffness * nz * nz + hoop * ny * ny)
            out[o + U] += scale * axial
            out[o + TX] += scale * circumferential * arms[i] ** 2
            out[o + V] += scale * circumferential * nz * nz  # the slip along t = (-n_z, n_y) moves the pipe too
            out[o + W] += scale * circumferential * ny * ny
            roll_coupling[i] = scale * circumferential * ny * arms[i]
    bit_p, rock, bit = params.bit, params.rock, state.bit
    u_dof = string.bit_dof
    if bit_p.law == BIT_RGD:
        if bit[B_REGIME] != REGIME_OFF_BOTTOM:
            out[u_dof] += scale * bit_p.blades * rock.zeta * rock.eps * bit_p.radius
            if bit[B_DOC] < rock.ramp_depth:  # wear flats still building up: steep W_f(d)
                out[u_dof] += scale * bit_p.blades * bit_p.radius * rock.wear_flat_length * rock.sigma / rock.ramp_depth
    elif bit[B_REGIME] != REGIME_OFF_BOTTOM:
        out[u_dof] += scale * params.weakening.rock_stiffness
    if bit[B_STUCK] > 0.5:
        out[u_dof + TX] += scale * (bit_p.stick_stiffness + c1 * bit_p.stick_damping)
    if cmd[C_MODE] == MODE_SPEED:
        # T = K_p e + K_i (z + dt e), e = ω_cmd - ω₁, ∂ω₁/∂q₁ = c₁
        out[TX] += scale * (params.drive.kp + params.drive.ki * dt) * c1
    mud_tangent(state.v, c1, scale, string, params.mud, out)


@kernel
def _add_rank_one(matrix, position, dofs, shape, coefficient):
    """matrix += coefficient · N Nᵀ on ``dofs`` (N = ``shape``), lower band storage in ``position`` order."""
    for r in range(dofs.size):
        pr = position[dofs[r]]
        for c in range(dofs.size):
            pc = position[dofs[c]]
            if pr >= pc:
                matrix[pr - pc, pc] += coefficient * shape[r] * shape[c]


#: Columns of a contact point's tangent coefficients (:func:`contact_point_coefficients`).
P_PLANE_V, P_PLANE_W, P_STICK_U, P_STICK_TX, N_POINT_TANGENT = 0, 1, 2, 3, 4


@kernel
def contact_point_coefficients(q, dt, c1, alpha, string, state, out):
    """The tangent of each contact point inside an element, as four stiffnesses per point.

    As :func:`tangent_diagonal` has them at a node: the normal and hoop stiffness and the
    friction's along y (``P_PLANE_V``, over the element's (v, θz) DOFs through the Hermite
    shapes) and z (``P_PLANE_W``, over (w, θy)), and the friction's axial (``P_STICK_U``) and
    torsional (``P_STICK_TX``) over the linear shapes of (u_a, u_b) and (θx_a, θx_b), scaled by
    (1+α) [N/m, N·m/rad]; zeros off the wall. The point's tangent block is coefficient × N Nᵀ.
    A point has no rolling coupling: one of its entries, θx_a with θy_b, falls outside the
    decoupled band, and adding its size to the two diagonals instead (which keeps the block
    semi-definite) made the iteration far slower (8.9 iterations per step against 3.6 without
    it on 30 m elements at 9 rad/s, measured).
    """
    elements, xis, lengths = string.point_element, string.point_xi, string.element_length
    scale = 1.0 + alpha
    n_nodes = q.size // N_DOF
    for p in range(elements.size):
        for c in range(N_POINT_TANGENT):
            out[p, c] = 0.0
        i = n_nodes + p
        a = N_DOF * elements[p]
        b = a + N_DOF
        h1, h2, h3, h4 = hermite(xis[p], lengths[elements[p]])
        y = h1 * q[a + V] + h2 * q[a + TZ] + h3 * q[b + V] + h4 * q[b + TZ]
        z = h1 * q[a + W] - h2 * q[a + TY] + h3 * q[b + W] - h4 * q[b + TY]
        r = math.sqrt(y * y + z * z)
        if r <= string.clearance[i]:
            continue
        ny, nz = y / r, z / r
        normal_stiffness = string.wall_stiffness[i] + c1 * string.wall_damping[i]
        hoop = state.normal[i] / r
        out[p, P_PLANE_V] = scale * (normal_stiffness * ny * ny + hoop * nz * nz)
        out[p, P_PLANE_W] = scale * (normal_stiffness * nz * nz + hoop * ny * ny)
        l1, l2 = 1.0 - xis[p], xis[p]
        v = state.v
        rate_c = (-nz * (h1 * v[a + V] + h2 * v[a + TZ] + h3 * v[b + V] + h4 * v[b + TZ])
                  + ny * (h1 * v[a + W] - h2 * v[a + TY] + h3 * v[b + W] - h4 * v[b + TY])
                  + string.contact_radius[i] * (l1 * v[a + TX] + l2 * v[b + TX]))
        circumferential, axial = friction_stiffness(
            string.stick_stiffness[i], string.stick_damping[i], state.wall_stuck[i], state.wall_force[i, 0],
            state.wall_force[i, 1], rate_c, l1 * v[a + U] + l2 * v[b + U], dt, c1)
        out[p, P_STICK_U] = scale * axial
        out[p, P_STICK_TX] = scale * circumferential * string.contact_radius[i] ** 2
        out[p, P_PLANE_V] += scale * circumferential * nz * nz  # the slip along t moves the pipe too
        out[p, P_PLANE_W] += scale * circumferential * ny * ny


@inline_kernel
def _point_shapes(string, p):
    """Node DOF offsets and shapes of point ``p``: (a, b, Hermite h1..h4, linear l_a, l_b)."""
    a = N_DOF * string.point_element[p]
    xi = string.point_xi[p]
    h1, h2, h3, h4 = hermite(xi, string.element_length[string.point_element[p]])
    return a, a + N_DOF, h1, h2, h3, h4, 1.0 - xi, xi


@kernel
def add_contact_point_blocks(string, coefficients, position, matrix):
    """matrix += Σ_p coefficient × N Nᵀ of every contact point (:func:`contact_point_coefficients`).

    The blocks stay inside one element and one DOF kind, so they fit both the node-major band
    (half-bandwidth 11) and the decoupled one (4); ``position`` maps a node-major DOF to its
    column (the identity for node-major storage).
    """
    bending = np.empty(4)
    bending_z = np.empty(4)
    linear = np.empty(2)
    plane_v = np.empty(4, dtype=np.int64)
    plane_w = np.empty(4, dtype=np.int64)
    pair_u = np.empty(2, dtype=np.int64)
    pair_tx = np.empty(2, dtype=np.int64)
    for p in range(string.point_element.size):
        a, b, h1, h2, h3, h4, l1, l2 = _point_shapes(string, p)
        bending[0], bending[1], bending[2], bending[3] = h1, h2, h3, h4
        bending_z[0], bending_z[1], bending_z[2], bending_z[3] = h1, -h2, h3, -h4
        plane_v[0], plane_v[1], plane_v[2], plane_v[3] = a + V, a + TZ, b + V, b + TZ
        plane_w[0], plane_w[1], plane_w[2], plane_w[3] = a + W, a + TY, b + W, b + TY
        linear[0], linear[1] = l1, l2
        pair_u[0], pair_u[1] = a + U, b + U
        pair_tx[0], pair_tx[1] = a + TX, b + TX
        _add_rank_one(matrix, position, plane_v, bending, coefficients[p, P_PLANE_V])
        _add_rank_one(matrix, position, plane_w, bending_z, coefficients[p, P_PLANE_W])
        _add_rank_one(matrix, position, pair_u, linear, coefficients[p, P_STICK_U])
        _add_rank_one(matrix, position, pair_tx, linear, coefficients[p, P_STICK_TX])


@kernel
def add_contact_point_product(string, coefficients, x, scale, out):
    """out += scale × P x, P = Σ_p coefficient × N Nᵀ the contact points' tangent blocks."""
    for p in range(string.point_element.size):
        a, b, h1, h2, h3, h4, l1, l2 = _point_shapes(string, p)
        s = scale * coefficients[p, P_PLANE_V] * (h1 * x[a + V] + h2 * x[a + TZ] + h3 * x[b + V] + h4 * x[b + TZ])
        out[a + V] += h1 * s
        out[a + TZ] += h2 * s
        out[b + V] += h3 * s
        out[b + TZ] += h4 * s
        s = scale * coefficients[p, P_PLANE_W] * (h1 * x[a + W] - h2 * x[a + TY] + h3 * x[b + W] - h4 * x[b + TY])
        out[a + W] += h1 * s
        out[a + TY] -= h2 * s
        out[b + W] += h3 * s
        out[b + TY] -= h4 * s
        s = scale * coefficients[p, P_STICK_U] * (l1 * x[a + U] + l2 * x[b + U])
        out[a + U] += l1 * s
        out[b + U] += l2 * s
        s = scale * coefficients[p, P_STICK_TX] * (l1 * x[a + TX] + l2 * x[b + TX])
        out[a + TX] += l1 * s
        out[b + TX] += l2 * s


@kernel
def contact_point_tangent(q, dt, c1, alpha, string, state, position, matrix):
    """Add the tangent of the contact points inside elements to the band ``matrix``.

    :func:`contact_point_coefficients` then :func:`add_contact_point_blocks`, for callers that
    keep no coefficients (statics, modes).
    """
    coefficients = np.empty((string.point_element.size, N_POINT_TANGENT))
    contact_point_coefficients(q, dt, c1, alpha, string, state, coefficients)
    add_contact_point_blocks(string, coefficients, position, matrix)
