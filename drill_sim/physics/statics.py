"""Static equilibrium: the string resting on the low side of the hole under gravity, preloaded.

Every run starts from here, not from a straight weightless string (docs/model.md §17). The wall friction is taken as unloaded at rest (the string was just laid down), which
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

from drill_sim.errors import StaticsError
from drill_sim.linalg import banded
from drill_sim.linalg._kernels import block_matvec_add
from drill_sim.physics import _kernels as kern
from drill_sim.physics import buckling
from drill_sim.physics import bundles as pb
from drill_sim.physics.dofs import N_DOF, TX, U, V
from drill_sim.physics.model import DrillstringModel


@dataclass(frozen=True)
class Equilibrium:
    q: np.ndarray  # displacements [m, rad]
    wob: float  # rock reaction on the bit [N] (0 off bottom)
    hook_load: float  # hook load that holds this state [N]
    axial_force: np.ndarray  # effective tension per element [N]
    normal_force: np.ndarray  # wall contact force per contact point, nodes first (DrillstringModel) [N]
    iterations: int


def solve_static(
    model: DrillstringModel,
    params: pb.Parameters,
    hook_load: float,
    on_bottom: bool,
    tol: float = 1e-9,
    max_iter: int = 60,
) -> Equilibrium:
    """Newton iteration on K q + f_nl(q) = f with contact, geometric stiffness, no friction."""
    n = model.n_dof
    fixed = model.fixed.copy()
    fixed[TX::N_DOF] = True
    bit_u = model.bit_node * N_DOF + U
    top_u = U
    fixed[bit_u if on_bottom else top_u] = True

    scratch = _Scratch(model, params, hook_load)
    q = np.zeros(n)
    resting = -(model.node_clearance + model.node_buoyed_weight / model.node_wall_stiffness)
    q[V::N_DOF] = np.where(model.node_buoyed_weight > 0, resting, 0.0)
    q[fixed] = 0.0

    scale = max(np.abs(model.constant_force).max(), abs(params.drive.vertical_weight - hook_load), 1e-9)
    g_free = np.where(fixed, 0.0, scratch.net_force(q, fixed))
    for iteration in range(1, max_iter + 1):
        if np.abs(g_free).max() <= tol * scale and iteration > 1:
            break
        tangent = model.stiffness + model.geometric_stiffness(scratch.trial.axial_force, q)
        scratch.add_contact_tangent(q, tangent)
        step = _descent_step(banded.pinned(tangent, fixed), g_free)
        q, g_free = _line_search(scratch, q, np.where(fixed, 0.0, step), g_free, fixed)
    else:
        raise StaticsError(_failure(model, params, hook_load, on_bottom, max_iter, np.abs(g_free).max() / scale))

    g = scratch.net_force(q, np.zeros(n, dtype=bool))
    if on_bottom:
        wob = max(0.0, -g[bit_u])
        hook = hook_load
    else:
        wob = 0.0
        hook = hook_load - g[top_u]  # the hook takes up the top node's reaction
    return Equilibrium(q, wob, hook, scratch.trial.axial_force.copy(), scratch.trial.normal.copy(), iteration)


def _descent_step(tangent: np.ndarray, g_free: np.ndarray) -> np.ndarray:
    """The Newton step -T⁻¹g, with T shifted toward its diagonal until the step goes downhill.

    Under compression a span whose contact points have lifted off has a negative stiffness, so
    T is indefinite and -T⁻¹g can climb the potential (toward a saddle: an unstable, buckled
    equilibrium). Adding μ·diag|T| (Levenberg 1944; Marquardt 1963), μ = 10⁻⁴ … 10⁴, restores
    a descent direction; an equilibrium found this way is a minimum, a stable one.
    """
    bands = (banded.BANDWIDTH, banded.BANDWIDTH)
    step = scipy.linalg.solve_banded(bands, banded.to_general_band(tangent), -g_free)
    shift = 1e-4
    while float(g_free @ step) >= 0.0 and shift <= 1e4:
        shifted = tangent.copy()
        shifted[0] += shift * np.abs(tangent[0])
        step = scipy.linalg.solve_banded(bands, banded.to_general_band(shifted), -g_free)
        shift *= 10.0
    return step


def _line_search(scratch: _Scratch, q: np.ndarray, step: np.ndarray, g_free: np.ndarray,
                 fixed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The Newton step if it lowers the residual, else the step to the energy minimum along it.

    Contact is piecewise linear: a full step computed with one set of points on the wall can
    lift others off or press new ones in, and Newton can cycle between contact sets (a long
    element near the top, held on the hole axis, touching down between its ends). Without
    friction the statics are the minimum of a potential E whose gradient is the residual g,
    so along the step E'(α) = g(q + α s)·s; a bisection on its sign (Dennis & Schnabel 1983,
    §6.3, exact line search) finds the minimum along s, and every iteration lowers E
    (:func:`_descent_step` makes s a descent direction).
    """
    norm = float(np.linalg.norm(g_free))
    full = q + step
    g_full = np.where(fixed, 0.0, scratch.net_force(full, fixed))
    if float(np.linalg.norm(g_full)) < norm or float(g_full @ step) <= 0.0 or float(g_free @ step) >= 0.0:
        return full, g_full
    low, high = 0.0, 1.0  # E'(0) < 0, E'(1) > 0: the minimum along the step is between
    for _ in range(12):
        middle = 0.5 * (low + high)
        g_mid = np.where(fixed, 0.0, scratch.net_force(q + middle * step, fixed))
        if float(g_mid @ step) > 0.0:
            high = middle
        else:
            low = middle
    best = q + max(low, 1.0 / 4096) * step
    return best, np.where(fixed, 0.0, scratch.net_force(best, fixed))


def start_equilibrium(model: DrillstringModel, params: pb.Parameters) -> Equilibrium:
    """The equilibrium a run of ``model.config`` starts from.

    With ``top_drive.initial_wob`` set, the hook load is the one that gives that WOB: on bottom
    and without friction the rock's reaction balances W_v - HL and the flow drag exactly, so
    the WOB is linear in the hook load with slope -1 and one solve at the configured hook load
    gives it.
    """
    td, bit = model.config.top_drive, model.config.bit
    on_bottom = bit.initial_standoff == 0.0
    eq = solve_static(model, params, td.initial_hook_load, on_bottom)
    if td.initial_wob is None or not on_bottom:
        return eq
    hook = eq.hook_load + eq.wob - td.initial_wob
    if hook < 0.0:
        raise StaticsError(f"top_drive.initial_wob {td.initial_wob:g} N exceeds what the string can push "
                           f"({eq.wob + eq.hook_load:g} N at zero hook load)")
    return solve_static(model, params, hook, on_bottom)


def _failure(model: DrillstringModel, params: pb.Parameters, hook_load: float, on_bottom: bool, iterations: int,
             residual: float) -> str:
    """Why statics failed, in one line: buckling under the nominal axial load if that explains it."""
    text = f"static equilibrium did not converge in {iterations} iterations (residual {residual:.3g} of the load scale)"
    if on_bottom:
        nominal = model.element_flow_force - (params.drive.vertical_weight - hook_load)
        loads = buckling.check(model, nominal)
        if loads.buckled:
            return f"{text}: {loads.describe()}"
    return text


class _Scratch:
    """The net force and contact tangent of a trial q outside the time stepper.

    Statics sees no friction (the string was just laid down), no damping, no rock under the
    bit (the rock surface is out of reach, so the bit carries nothing: the caller holds it) and
    the hook load as a fixed force.
    """

    def __init__(self, model: DrillstringModel, params: pb.Parameters, hook_load: float) -> None:
        nn = model.n_contacts
        self.model = model
        self.stiffness = banded.to_blocks(model.stiffness)
        self.node_major = np.arange(model.n_dof)  # contact_point_tangent's position map for node-major storage
        self.string = pb.string_arrays(model)._replace(wall_damping=np.zeros(nn), stick_damping=np.zeros(nn))
        self.params = params._replace(contact=pb.ContactParameters(mu_s=0.0, mu_k=0.0),
                                      bit=params.bit._replace(law=pb.BIT_RGD))
        self.cmd = pb.new_commands()
        self.cmd[pb.C_HOOK] = hook_load
        self.committed = pb.new_step_state(model)
        self.trial = pb.new_step_state(model)
        self.surface = pb.new_rock_surface(4)
        self.surface.position[:] = 1e30  # rock out of reach

    def net_force(self, q: np.ndarray, fixed: np.ndarray) -> np.ndarray:
        """K q + f_nl(q) - f_ext at rest, zero on ``fixed``."""
        self.committed.q[:] = q  # no slip over the "step": friction carries nothing
        kern.nonlinear_force(q, np.zeros_like(q), 1.0, self.string, self.params, self.cmd, self.committed,
                             self.surface, self.trial)
        g = self.trial.g
        block_matvec_add(self.stiffness[0], self.stiffness[1], q, 1.0, g)
        g[fixed] = 0.0
        return g.copy()

    def add_contact_tangent(self, q: np.ndarray, tangent: np.ndarray) -> None:
        """Add the wall contact's tangent at ``q`` (no stick, no bit, no drive) to the node-major band ``tangent``."""
        diagonal = np.zeros(q.size)
        state = self.trial._replace(wall_stuck=np.zeros_like(self.trial.wall_stuck))
        torque_mode = self.cmd.copy()
        torque_mode[pb.C_MODE] = pb.MODE_TORQUE
        no_roll = np.zeros(self.model.n_nodes)  # no friction at rest, so no rolling coupling
        kern.tangent_diagonal(q, 1.0, 0.0, 0.0, self.string, self.params, torque_mode, state, diagonal, no_roll)
        bit_u = self.string.bit_dof
        diagonal[bit_u] = 0.0
        diagonal[bit_u + TX] = 0.0
        tangent[0] += diagonal
        kern.contact_point_tangent(q, 1.0, 0.0, 0.0, self.string, state, self.node_major, tangent)
