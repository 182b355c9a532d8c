"""Static equilibrium: the string resting on the low side of the hole under gravity, preloaded.

Every run starts from here, not from a straight weightless string (MODEL-NOTES, "Initial
state"). The wall friction is taken as unloaded at rest (the string was just laid down), which
leaves the problem determinate; friction builds up from the first step. Torsion is unloaded.

Axial support: with the bit on bottom (``bit.initial_standoff == 0``) the bit is held by the
rock and the hook-side force W_v - HL₀ compresses the string; the rock's reaction is the
initial WOB. Off bottom (standoff > 0) the hook holds the top node and carries the string, so
the initial hook load is whatever makes the top force balance the flow drag.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from drill_sim.physics import _kernels as kern
from drill_sim.physics.model import DOF, N_DOF, DrillstringModel
from drill_sim.linalg import banded


@dataclass(frozen=True)
class Equilibrium:
    q: np.ndarray  # displacements [m, rad]
    wob: float  # rock reaction on the bit [N] (0 off bottom)
    hook_load: float  # hook load that holds this state [N]
    axial_force: np.ndarray  # effective tension per element [N]
    normal_force: np.ndarray  # wall contact force per node [N]
    iterations: int


def _full_band(ab: np.ndarray) -> np.ndarray:
    """Lower symmetric band → LAPACK general band (l = u = bandwidth) for solve_banded."""
    bw = ab.shape[0] - 1
    n = ab.shape[1]
    full = np.zeros((2 * bw + 1, n))
    for k in range(bw + 1):
        full[bw + k, : n - k] = ab[k, : n - k]  # sub-diagonals
        full[bw - k, k:] = ab[k, : n - k]  # super-diagonals
    return full


def solve_static(
    model: DrillstringModel,
    params: np.ndarray,
    hook_load: float,
    on_bottom: bool,
    tol: float = 1e-9,
    max_iter: int = 60,
) -> Equilibrium:
    """Newton iteration on K q + f_nl(q) = f with contact, geometric stiffness, no friction."""
    n = model.n_dof
    fixed = model.fixed.copy()
    fixed[DOF["theta_x"] :: N_DOF] = True
    bit_u = model.dof(model.bit_node, "u")
    top_u = model.dof(0, "u")
    fixed[bit_u if on_bottom else top_u] = True

    static_params = params.copy()
    static_params[kern.P_MU_S] = 0.0
    static_params[kern.P_MU_K] = 0.0
    cmd = np.zeros(kern.C_COUNT)
    cmd[kern.C_HOOK] = hook_load
    zeros = np.zeros(n)

    q = np.zeros(n)
    resting = -(model.node_clearance + model.node_buoyed_weight / model.node_wall_stiffness)
    q[DOF["v"] :: N_DOF] = np.where(model.node_buoyed_weight > 0, resting, 0.0)
    q[fixed] = 0.0

    scratch = _Scratch(model)
    scale = max(np.abs(model.constant_force).max(), abs(params[kern.P_WV] - hook_load), 1e-9)
    for iteration in range(1, max_iter + 1):
        g = scratch.net_force(q, zeros, model, static_params, cmd, fixed)
        g_free = np.where(fixed, 0.0, g)
        if np.abs(g_free).max() <= tol * scale and iteration > 1:
            break
        tangent = model.stiffness + model.geometric_stiffness(scratch.axial_force, q)
        diag = np.zeros(n)
        kern.tangent_diagonal(q, 1.0, model.node_clearance, model.node_contact_radius, model.node_wall_stiffness,
                              zeros[: model.n_nodes], zeros[: model.n_nodes], zeros[: model.n_nodes],
                              np.zeros(model.n_nodes, dtype=np.int8), scratch.normal, model.bit_node * N_DOF,
                              static_params, np.array([1.0, 0, 0, 1.0]), scratch.bit, 0.0, 0.0, diag)
        diag[bit_u] = 0.0
        diag[model.dof(model.bit_node, "theta_x")] = 0.0
        tangent[0] += diag
        _pin(tangent, fixed)
        step = scipy.linalg.solve_banded((banded.BANDWIDTH, banded.BANDWIDTH), _full_band(tangent), -g_free)
        q += np.where(fixed, 0.0, step)
    else:
        raise RuntimeError(f"static equilibrium did not converge in {max_iter} iterations")

    g = scratch.net_force(q, zeros, model, static_params, cmd, np.zeros(n, dtype=bool))
    if on_bottom:
        wob = max(0.0, -g[bit_u])
        hook = hook_load
    else:
        wob = 0.0
        hook = hook_load - g[top_u]  # the hook takes up the top node's reaction
    return Equilibrium(q, wob, hook, scratch.axial_force.copy(), scratch.normal.copy(), iteration)


def _pin(ab: np.ndarray, fixed: np.ndarray) -> None:
    """Replace the rows and columns of fixed DOFs by the identity (in band storage)."""
    bands, n = ab.shape
    for i in np.flatnonzero(fixed):
        ab[:, i] = 0.0
        for k in range(1, bands):
            if i - k >= 0:
                ab[k, i - k] = 0.0
        ab[0, i] = 1.0


class _Scratch:
    """Work arrays for evaluating the net force outside the time stepper."""

    def __init__(self, model: DrillstringModel) -> None:
        nn = model.n_nodes
        self.stiffness = banded.to_blocks(model.stiffness)
        self.no_damping = tuple(np.zeros_like(block) for block in self.stiffness)
        self.g = np.zeros(model.n_dof)
        self.f_t = np.zeros((nn, 2))
        self.stuck = np.zeros(nn, dtype=np.int8)
        self.normal = np.zeros(nn)
        self.bit = np.zeros(kern.B_COUNT)
        self.drive = np.zeros(kern.D_COUNT)
        self.axial_force = np.zeros(model.element_length.size)
        self.hist_phi = np.zeros(4)
        self.hist_u = np.full(4, 1e30)  # rock surface out of reach: no bit forces in statics
        self.meta = np.array([0, 1], dtype=np.int64)

    def net_force(self, q, v, model, params, cmd, fixed) -> np.ndarray:
        nn = model.n_nodes
        kern.net_force(q, v, q, 1.0, self.stiffness, self.no_damping, model.constant_force,
                       fixed, model.element_length, model.element_axial_stiffness, model.element_flow_force,
                       model.element_spin_inertia, model.node_clearance,
                       model.node_contact_radius, model.node_wall_stiffness, np.zeros(nn), model.node_stick_stiffness, np.zeros(nn),
                       model.bit_node * N_DOF, _rgd(params), cmd, np.zeros((nn, 2)), np.zeros(nn, dtype=np.int8),
                       np.zeros(kern.B_COUNT), np.zeros(kern.D_COUNT), self.hist_phi, self.hist_u, self.meta, self.g,
                       self.f_t, self.stuck, self.normal, self.bit, self.drive, self.axial_force)
        return self.g.copy()


def _rgd(params: np.ndarray) -> np.ndarray:
    """Static evaluation uses the RGD branch with no rock, so the bit carries nothing."""
    p = params.copy()
    p[kern.P_BIT_LAW] = kern.BIT_RGD
    return p
