"""Wall contact inside long elements: the points, their tangent, and coarse meshes that hold.

A long element lies on the wall along its length, not only at its nodes; the model samples the
wall at points no further apart than ``contact.point_spacing`` (physics/model.py). Checked here:
the points share the wall exactly, the consistent tangent is the derivative of the force, the
wall carries the string's buoyed weight on any mesh, and statics and stepping of the default
rig work from 5 m to 50 m elements (issue 13).
"""

from __future__ import annotations

import numpy as np
import pytest

from drill_sim import config
from drill_sim.errors import StaticsError
from drill_sim.linalg import banded
from drill_sim.physics import _kernels as kern
from drill_sim.physics import bundles as pb
from drill_sim.physics.dofs import N_DOF, TX, TY, TZ, U, V, W
from drill_sim.physics.model import build_model
from drill_sim.physics.statics import solve_static
from drill_sim.stepping.simulator import Simulator


def test_points_cut_each_long_element_into_equal_spans_that_share_the_wall() -> None:
    cfg = config.load("config/default.yaml", ["mesh.max_element_length=30"])
    model = build_model(cfg)
    per_element = np.bincount(model.contact_element, minlength=model.element_length.size)
    spans = model.element_length / (per_element + 1)
    assert spans.max() <= cfg.contact.point_spacing + 1e-9
    assert np.all(model.contact_xi > 0) and np.all(model.contact_xi < 1)
    # the wall's stiffness is k_im per metre of pipe, whatever the mesh: Σ L_c = the string's length
    assert model.contact_wall_stiffness.sum() == pytest.approx(cfg.contact.wall_stiffness * model.length, rel=1e-12)


def test_a_mesh_at_the_point_spacing_has_contact_at_the_nodes_only() -> None:
    model = build_model(config.load("config/default.yaml"))
    assert model.n_contacts == model.n_nodes and model.contact_element.size == 0


def test_hermite_shape_functions_interpolate_a_cubic_exactly() -> None:
    """w(x) = x³ - 2x² + x + 3 on [0, l]: nodal values and slopes reproduce it at every ξ."""
    length = 7.0

    def w(x: float) -> float:
        return x**3 - 2 * x**2 + x + 3

    def slope(x: float) -> float:
        return 3 * x**2 - 4 * x + 1

    for xi in (0.0, 0.2, 0.5, 0.9, 1.0):
        n1, n2, n3, n4 = kern.hermite(xi, length)
        value = n1 * w(0.0) + n2 * slope(0.0) + n3 * w(length) + n4 * slope(length)
        assert value == pytest.approx(w(xi * length), rel=1e-12)


def _pressed_string(rng: np.random.Generator, friction: bool = False):
    """A short coarse string pressed into the wall with random bending (frictionless unless asked)."""
    no_friction = [] if friction else ["contact.static_friction=0", "contact.kinetic_friction=0"]
    cfg = config.load("config/default.yaml", ["mesh.max_element_length=30", "sections.0.length=90", *no_friction])
    model = build_model(cfg)
    string = pb.string_arrays(model)._replace(wall_damping=np.zeros(model.n_contacts),
                                              stick_damping=np.zeros(model.n_contacts))
    params = pb.parameters(cfg, model)._replace(contact=pb.ContactParameters(0.0, 0.0))
    q = np.zeros(model.n_dof)
    q[V::N_DOF] = -(model.node_clearance + 0.002)
    q[W::N_DOF] = 1e-3 * rng.standard_normal(model.n_nodes)
    q[TY::N_DOF] = 1e-4 * rng.standard_normal(model.n_nodes)
    q[TZ::N_DOF] = 1e-4 * rng.standard_normal(model.n_nodes)
    return model, string, params, q


def test_point_tangent_is_the_derivative_of_the_wall_force() -> None:
    """Forward differences of wall_forces against tangent_diagonal + contact_point_tangent, 1e-4 relative."""
    model, string, params, q = _pressed_string(np.random.default_rng(7))

    def force(x: np.ndarray):
        committed, trial = pb.new_step_state(model), pb.new_step_state(model)
        committed.q[:] = x
        kern.wall_forces(x, np.zeros_like(x), string, params.contact, committed, trial)
        return trial.g.copy(), trial

    g0, state = force(q)
    assert model.contact_element.size > 0 and np.count_nonzero(state.normal[model.n_nodes:]) > 0
    band, diagonal = banded.empty_band(model.n_dof), np.zeros(model.n_dof)
    kern.tangent_diagonal(q, 1.0, 0.0, 0.0, string, params, pb.new_commands(), state, diagonal,
                          np.zeros(model.n_nodes))
    band[0] += diagonal
    kern.contact_point_tangent(q, 1.0, 0.0, 0.0, string, state, np.arange(model.n_dof), band)
    tangent = banded.to_dense(band)
    planes = ((V, TZ), (W, TY))  # the tangent leaves out the v-w coupling of n nᵀ (decoupled solve)
    step = 1e-7
    for plane in planes:
        dofs = [d for d in range(N_DOF, model.n_dof - N_DOF) if d % N_DOF in plane]
        for column in dofs:
            x = q.copy()
            x[column] += step
            numeric = (force(x)[0] - g0) / step
            # off a node's own diagonal (the hoop term there is exact too) within the plane
            rows = [r for r in dofs if r // N_DOF != column // N_DOF or r == column]
            scale = np.abs(numeric[rows]).max()
            assert np.abs(numeric[rows] - tangent[rows, column]).max() <= 1e-4 * scale, column


def test_the_point_tangent_fits_the_decoupled_band() -> None:
    """Its blocks stay inside one element and one DOF kind: within the decoupled half-bandwidth 4."""
    model, string, params, q = _pressed_string(np.random.default_rng(3), friction=True)
    committed, trial = pb.new_step_state(model), pb.new_step_state(model)
    committed.q[:] = q
    kern.wall_forces(q, np.zeros_like(q), string, params.contact, committed, trial)
    trial.wall_stuck[:] = 1  # the stick springs too
    position = banded.decoupled_order(model.n_nodes)
    decoupled = np.zeros((banded.DECOUPLED_BANDWIDTH + 1, model.n_dof))
    kern.contact_point_tangent(q, 1.0, 0.0, 0.0, string, trial, position, decoupled)
    node_major = banded.empty_band(model.n_dof)
    kern.contact_point_tangent(q, 1.0, 0.0, 0.0, string, trial, np.arange(model.n_dof), node_major)
    assert np.abs(banded.to_decoupled(node_major, position) - decoupled).max() == 0.0
    n = model.n_nodes
    theta_x = position[TX::N_DOF]
    assert np.abs(decoupled[:, :n]).max() > 0 and np.abs(decoupled[0, theta_x]).max() > 0  # stick on u and θx


def test_the_point_product_is_the_point_blocks_times_a_vector() -> None:
    """add_contact_point_product (the Newton update's T Δ) and add_contact_point_blocks are one P, to rounding."""
    rng = np.random.default_rng(5)
    model, string, params, q = _pressed_string(rng, friction=True)
    committed, trial = pb.new_step_state(model), pb.new_step_state(model)
    committed.q[:] = q
    kern.wall_forces(q, np.zeros_like(q), string, params.contact, committed, trial)
    trial.wall_stuck[: model.n_nodes + model.contact_element.size // 2] = 1  # some points stuck, some sliding
    coefficients = np.zeros((model.contact_element.size, kern.N_POINT_TANGENT))
    kern.contact_point_coefficients(q, 0.002, 400.0, -0.05, string, trial, coefficients)
    assert np.count_nonzero(coefficients[:, kern.P_STICK_TX]) > 0 and np.count_nonzero(coefficients[:, kern.P_STICK_TX] == 0) > 0
    band = banded.empty_band(model.n_dof)
    kern.add_contact_point_blocks(string, coefficients, np.arange(model.n_dof), band)
    x = rng.standard_normal(model.n_dof)
    product = np.zeros(model.n_dof)
    kern.add_contact_point_product(string, coefficients, x, -1.0, product)
    expected = -(banded.to_dense(band) @ x)
    assert np.abs(product - expected).max() <= 1e-12 * np.abs(expected).max()


@pytest.mark.parametrize("element", [10.0, 25.0])
def test_every_step_satisfies_its_equation_of_motion_to_the_solver_tolerance(element: float) -> None:
    """M a₁ + (1+α) g₁ - α g₀ = 0 to ``solver.tolerance`` × force scale after each committed step.

    The Newton update keeps the residual's linear part without products through S_lin Δ = -R - T Δ;
    on a coarse mesh T includes the points' element blocks, which it once left out: the steps then
    converged to a residual 19× the tolerance (mesh 25 m).
    """
    from drill_sim.linalg._kernels import block_matvec_add

    sim = Simulator(config.load("config/default.yaml", [f"mesh.max_element_length={element}"]))
    assert (sim.string.point_element.size > 0) == (element > sim.config.contact.point_spacing)
    sim.advance(1.0)
    worst = 0.0
    for _ in range(100):
        g0 = sim.state.g.copy()
        sim.step()
        state = sim.state.kernel_state
        residual = np.zeros(state.a.size)
        block_matvec_add(sim.matrices.mass[0], sim.matrices.mass[1], state.a, 1.0, residual)
        residual += (1.0 + sim.alpha) * state.g - sim.alpha * g0
        residual[sim.model.fixed] = 0.0
        worst = max(worst, np.abs(residual).max() / sim.force_scale)
    assert worst <= sim.config.solver.tolerance * 1.001


@pytest.mark.parametrize("element", [30.0, 50.0])
def test_the_wall_carries_the_buoyed_weight_on_a_coarse_mesh(element: float) -> None:
    """Frictionless at rest, the wall force over the drill pipe is its buoyed weight (1 %)."""
    cfg = config.load("config/default.yaml", [f"mesh.max_element_length={element}"])
    model = build_model(cfg)
    eq = solve_static(model, pb.parameters(cfg, model), cfg.top_drive.initial_hook_load, on_bottom=True)
    position = np.r_[model.node_x, model.node_x[model.contact_element]
                     + model.contact_xi * model.element_length[model.contact_element]]
    drill_pipe = (position > 200.0) & (position < 2400.0)  # away from the top and the heavy pipe
    share = model.contact_wall_stiffness / cfg.contact.wall_stiffness  # metres of pipe per contact point
    middle = int(np.argmin(np.abs(model.node_x - 1300.0)))
    per_metre = model.node_buoyed_weight[middle] / model.node_tributary[middle]
    assert eq.normal_force[drill_pipe].sum() == pytest.approx(per_metre * share[drill_pipe].sum(), rel=0.01)


@pytest.mark.slow
@pytest.mark.parametrize("element", [5.0, 20.0, 30.0, 50.0])
def test_the_default_rig_starts_and_drills_on_meshes_from_5_to_50_m(element: float) -> None:
    """Issue 13: statics and stepping on every mesh; the WOB at rest is the 10 m mesh's (0.1 %)."""
    cfg = config.load("config/default.yaml", [f"mesh.max_element_length={element}", "top_drive.initial_speed_cmd=6"])
    sim = Simulator(cfg)
    reference = Simulator(config.load("config/default.yaml")).equilibrium.wob
    assert sim.equilibrium.wob == pytest.approx(reference, rel=1e-3)
    sim.advance(4.0)
    out = sim.outputs()
    assert np.all(np.isfinite(sim.state.q)) and out.wob > 0.5 * reference and out.top_drive_speed > 3.0


def test_contact_points_too_far_apart_for_the_compression_name_the_spacing() -> None:
    cfg = config.load("config/default.yaml", ["mesh.max_element_length=30", "contact.point_spacing=30"])
    with pytest.raises(StaticsError, match=r"buckled.*contact.point_spacing below"):
        Simulator(cfg)


@pytest.mark.parametrize(("stribeck", "omega"), [(0.0, 2.0), (0.3, 0.5), (0.3, 2.0), (0.3, 20.0), (0.05, 2.0)])
def test_a_sliding_contact_carries_the_stribeck_friction_of_its_slip_speed(stribeck: float, omega: float) -> None:
    """F_c = μ(v) F_n, μ(v) = μ_k + (μ_s - μ_k) exp(-v/v_s), v = R_c ω the contact point's slip speed;
    v_s = 0 is μ_k (the original model). Exact to rounding: the return mapping slides at capacity."""
    cfg = config.load("config/default.yaml", ["sections.0.length=90", f"contact.stribeck_speed={stribeck}"])
    model = build_model(cfg)
    string = pb.string_arrays(model)
    params = pb.parameters(cfg, model)
    committed, trial = pb.new_step_state(model), pb.new_step_state(model)
    q, v = np.zeros(model.n_dof), np.zeros(model.n_dof)
    node = 5
    q[N_DOF * node + V] = -(model.node_clearance[node] + 0.001)
    v[N_DOF * node + TX] = omega
    q[N_DOF * node + TX] = 1.0  # a turn far beyond the stick spring's reach (R_c · 1 rad ≫ s_0): sliding
    committed.q[:] = q
    committed.q[N_DOF * node + TX] = 0.0
    kern.wall_forces(q, v, string, params.contact, committed, trial)
    speed = model.contact_radius[node] * omega
    c = cfg.contact
    mu = c.kinetic_friction if stribeck == 0.0 else (
        c.kinetic_friction + (c.static_friction - c.kinetic_friction) * np.exp(-speed / stribeck))
    assert trial.wall_stuck[node] == 0
    assert abs(trial.wall_force[node, 0]) == pytest.approx(mu * trial.normal[node], rel=1e-12)


@pytest.mark.parametrize("stuck", [True, False])
def test_the_friction_tangent_is_the_derivative_of_the_wall_force(stuck: bool) -> None:
    """tangent_diagonal's friction part against central differences of wall_forces at one node, 1e-6.

    Stuck: the stick spring k_t on u, k_t R_c² on θx, along the hoop direction t on the lateral
    DOFs, and k_t n_y R_c between w and θx (the rolling coupling the decoupled factor keeps). Sliding steadily round the hole at ω (slip R_c ω Δt this step, friction μ_k F_n
    against it): the radial return's (μ_k F_n/|f|) k_t across the slip, on u, and nothing along it.
    The ratio's |f| = μ_k F_n + (k_t Δt + c_t) R_c ω is exact for this steady slip.
    """
    cfg = config.load("config/default.yaml", ["sections.0.length=90"])
    model = build_model(cfg)
    string, params = pb.string_arrays(model), pb.parameters(cfg, model)
    node, dt, omega = 4, 2e-3, 0.0 if stuck else 2.0
    o = N_DOF * node
    q, v = np.zeros(model.n_dof), np.zeros(model.n_dof)
    q[o + V] = -(model.node_clearance[node] + 0.001)  # on the low side: n = (-1, 0), t = (0, -1)
    v[o + TX] = omega
    committed, trial = pb.new_step_state(model), pb.new_step_state(model)
    committed.q[:] = q
    kern.wall_forces(q, v, string, params.contact, committed, trial)
    normal = trial.normal[node]
    q[o + TX] += omega * dt if not stuck else 1e-6
    committed.wall_stuck[node] = 1 if stuck else 0
    committed.wall_force[node] = (0.0, 0.0) if stuck else (-cfg.contact.kinetic_friction * normal, 0.0)

    def force(x: np.ndarray) -> tuple[np.ndarray, pb.StepState]:
        out = pb.new_step_state(model)
        kern.wall_forces(x, v, string, params.contact, committed, out)
        return out.g.copy(), out

    g, state = force(q)
    assert bool(state.wall_stuck[node]) is stuck
    state.v[:] = v  # the iterate's velocity, as a step's trial has it
    tangent, roll = np.zeros(model.n_dof), np.zeros(model.n_nodes)
    kern.tangent_diagonal(q, dt, 0.0, 0.0, string, params, pb.new_commands(), state, tangent, roll)
    for dof in (o + U, o + TX, o + W):
        h = 1e-9
        up, down = q.copy(), q.copy()
        up[dof] += h
        down[dof] -= h
        numeric = (force(up)[0][dof] - force(down)[0][dof]) / (2 * h)
        assert tangent[dof] == pytest.approx(numeric, rel=1e-6, abs=1e-6 * abs(tangent[o + U])), dof - o
    up, down = q.copy(), q.copy()
    up[o + W] += 1e-9
    down[o + W] -= 1e-9
    numeric_roll = (force(up)[0][o + TX] - force(down)[0][o + TX]) / 2e-9  # ∂g_θx/∂w: the rolling coupling
    assert roll[node] == pytest.approx(numeric_roll, rel=1e-6, abs=1e-6 * abs(tangent[o + U]))
    k_t, arm = string.stick_stiffness[node], string.contact_radius[node]
    if stuck:
        assert roll[node] == pytest.approx(-k_t * arm, rel=1e-12)  # k_t n_y R_c, n_y = -1
        assert tangent[o + U] == pytest.approx(k_t, rel=1e-12)
        assert tangent[o + TX] == pytest.approx(k_t * arm**2, rel=1e-12)
    else:
        capacity = cfg.contact.kinetic_friction * normal
        ratio = capacity / (capacity + (k_t * dt + string.stick_damping[node]) * arm * omega)
        assert tangent[o + U] == pytest.approx(k_t * ratio, rel=1e-12)
        assert 0.0 < ratio < 1.0 and tangent[o + TX] == pytest.approx(0.0, abs=1e-9 * k_t)
