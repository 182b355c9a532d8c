"""The mud's viscous torque and drag on the pipe against exact Couette flow."""

from __future__ import annotations

import math
from decimal import Decimal, localcontext

import numpy as np
import pytest
import scipy.integrate
import scipy.optimize
from hypothesis import given, settings
from hypothesis import strategies as st

from drill_sim import config
from drill_sim.physics import _kernels as kern
from drill_sim.physics import bundles as pb
from drill_sim.physics.dofs import N_DOF, TX, U
from drill_sim.physics.model import build_model

R, H = 0.0635, 0.108  # 5 in pipe in an 8½ in hole [m]


def mud(rheology: int, mu_p=0.02, tau_y=7.0, k=0.5, n=0.6, yield_speed=0.05) -> pb.MudParameters:
    """The mud bundle of one node: the pipe of radius R in the hole of radius H."""
    return pb.mud_parameters(rheology, mu_p, tau_y, k, n, yield_speed, np.array([R]), H)


def couette_torque(omega: float, law: pb.MudParameters) -> tuple[float, float]:
    torque, slope, _ = kern.couette_flow(omega, 0, law)
    return torque, slope


def exact_torque(omega: float, shear_rate) -> float:
    """Torque per metre t at which ∫ γ̇(τ(r)) dr / r from R to R_h equals Ω, τ(r) = t/(2π r²).

    An independent route to the same Couette solution: numerical quadrature of the velocity
    profile for the given constitutive law γ̇(τ) and a root find on t.
    """
    def spin(t: float) -> float:
        return scipy.integrate.quad(lambda r: shear_rate(t / (2 * math.pi * r * r)) / r, R, H, limit=200)[0]
    return scipy.optimize.brentq(lambda t: spin(t) - omega, 1e-9, 1e6, xtol=1e-13, rtol=1e-12)


@pytest.mark.parametrize("omega", [0.5, 3.0, 12.0])
def test_newtonian_torque_is_the_couette_solution(omega: float) -> None:
    t, slope = couette_torque(omega, mud(pb.MUD_NEWTONIAN))
    assert t == pytest.approx(4 * math.pi * 0.02 * omega * R**2 * H**2 / (H**2 - R**2), rel=1e-12)
    assert t == pytest.approx(exact_torque(omega, lambda tau: tau / 0.02), rel=1e-8)
    assert slope == pytest.approx(t / omega, rel=1e-12)


@settings(max_examples=25, deadline=None)
@given(omega=st.floats(0.06, 30.0), mu_p=st.floats(0.005, 0.08), tau_y=st.floats(0.5, 20.0))
def test_bingham_torque_matches_the_integrated_profile(omega: float, mu_p: float, tau_y: float) -> None:
    """Both regimes: a plug at the hole wall (slow) and the whole gap sheared (fast)."""
    t, slope = couette_torque(omega, mud(pb.MUD_BINGHAM, mu_p=mu_p, tau_y=tau_y))
    expected = exact_torque(omega, lambda tau: max(tau - tau_y, 0.0) / mu_p)
    assert t == pytest.approx(expected, rel=1e-6)
    h = 1e-6 * omega
    numeric = (couette_torque(omega + h, mud(pb.MUD_BINGHAM, mu_p=mu_p, tau_y=tau_y))[0]
               - couette_torque(omega - h, mud(pb.MUD_BINGHAM, mu_p=mu_p, tau_y=tau_y))[0]) / (2 * h)
    assert slope == pytest.approx(numeric, rel=1e-4)


@settings(max_examples=25, deadline=None)
@given(omega=st.floats(0.06, 30.0), k=st.floats(0.05, 2.0), n=st.floats(0.3, 1.2))
def test_power_law_torque_matches_the_integrated_profile(omega: float, k: float, n: float) -> None:
    t, _ = couette_torque(omega, mud(pb.MUD_POWER_LAW, k=k, n=n))
    assert t == pytest.approx(exact_torque(omega, lambda tau: (tau / k) ** (1.0 / n)), rel=1e-6)


def test_torque_opposes_the_spin_and_ramps_through_rest() -> None:
    law = mud(pb.MUD_BINGHAM)
    static = 2 * math.pi * 7.0 * R**2  # the yield torque per metre that holds a pipe at rest
    at_ramp, _ = couette_torque(0.05, law)
    assert at_ramp > static
    assert couette_torque(-3.0, law)[0] == -couette_torque(3.0, law)[0]
    assert couette_torque(0.0, law)[0] == 0.0
    assert couette_torque(0.025, law)[0] == pytest.approx(0.5 * at_ramp)


def test_newtonian_axial_drag_is_the_annular_couette_solution() -> None:
    c = kern.couette_flow(0.0, 0, mud(pb.MUD_NEWTONIAN))[2]
    assert c == pytest.approx(2 * math.pi * 0.02 / math.log(H / R), rel=1e-12)


def test_power_law_axial_drag_takes_the_apparent_viscosity_at_the_pipe_wall() -> None:
    """c_a = 2π μ_app / ln(R_h/R), μ_app = K γ̇_wⁿ⁻¹ of the rotational flow at Ω (at Ω_y below it)."""
    k, n = 0.5, 0.6
    law = mud(pb.MUD_POWER_LAW, k=k, n=n)
    for omega in (0.01, 0.5, 3.0, 12.0):
        speed = max(omega, 0.05)
        # γ̇ at the pipe wall from the profile: τ_w = t/(2πR²), γ̇_w = (τ_w/K)^(1/n)
        wall_rate = (exact_torque(speed, lambda tau: (tau / k) ** (1.0 / n)) / (2 * math.pi * R**2) / k) ** (1.0 / n)
        expected = 2 * math.pi * k * wall_rate ** (n - 1.0) / math.log(H / R)
        assert kern.couette_flow(omega, 0, law)[2] == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize("rheology", ["newtonian", "bingham", "power_law"])
def test_the_string_feels_the_mud_per_node(rheology: str) -> None:
    """nonlinear_force adds t(Ω) L_i on θx and c_a u̇ L_i on u at every node, nothing with rheology none."""
    cfg = config.load(None, ["sections.0.length=300", f"mud.rheology={rheology}"])
    model = build_model(cfg)
    string, params = pb.string_arrays(model), pb.parameters(cfg, model)
    v = np.zeros(model.n_dof)
    v[TX::N_DOF] = 2.0
    v[U::N_DOF] = 0.01
    q = np.zeros(model.n_dof)
    committed, trial = pb.new_step_state(model), pb.new_step_state(model)
    surface = pb.new_rock_surface(4)
    surface.position[:] = 1e30
    kern.nonlinear_force(q, v, 1e-3, string, params, pb.new_commands(), committed, surface, trial)
    with_mud = trial.g.copy()
    kern.nonlinear_force(q, v, 1e-3, string, params._replace(mud=params.mud._replace(rheology=pb.MUD_NONE)),
                         pb.new_commands(), committed, surface, trial)
    extra = with_mud - trial.g
    hole = 0.5 * cfg.well.hole_diameter
    m = cfg.mud
    one_node = [pb.mud_parameters(params.mud.rheology, m.plastic_viscosity, m.yield_point, m.consistency, m.flow_index,
                                  m.yield_speed, np.array([r]), hole)
                for r in model.node_pipe_radius]  # each node's annulus on its own: the per-node bundle is no shortcut
    torque = np.array([couette_torque(2.0, law)[0] for law in one_node])
    rounding = 1e-12 * np.abs(with_mud).max()  # extra is a difference of two force vectors
    np.testing.assert_allclose(extra[TX::N_DOF], torque * string.tributary, rtol=1e-9, atol=rounding)
    drag = np.array([kern.couette_flow(2.0, 0, law)[2] for law in one_node])
    np.testing.assert_allclose(extra[U::N_DOF], drag * 0.01 * string.tributary, rtol=1e-9, atol=rounding)
    assert string.tributary.sum() == pytest.approx(model.length)


def _plug_root(target: float) -> Decimal:
    """x > 1 of x - 1 - ln x = target, by Newton in 50-digit decimal arithmetic."""
    t = Decimal(target)
    x = 1 + t + (2 * t).sqrt()  # above the root: the iteration descends monotonically
    for _ in range(500):
        step = (x - 1 - x.ln() - t) / (1 - 1 / x)
        x -= step
        if abs(step) < Decimal(10) ** -45:
            break
    return x


@settings(max_examples=200, deadline=None)
@given(fraction=st.floats(1e-6, 1.0, exclude_max=True), tau_y=st.floats(0.5, 30.0), radius=st.floats(0.03, 0.1))
def test_bingham_plug_torque_is_the_exact_root(fraction: float, tau_y: float, radius: float) -> None:
    """The plug regime's root x to 1e-12: the series start and the stopping rule lose nothing measurable.

    The speed is a fraction of the one at which the whole gap starts to shear, so every
    example has the plug at the hole wall, down to the smallest s the ramp allows.
    """
    mu_p, hole = 0.02, 0.108
    law = pb.mud_parameters(pb.MUD_BINGHAM, mu_p, tau_y, 0.5, 0.6, 1e-9, np.array([radius]), hole)
    speed = fraction * float(law.full_shear_speed[0])
    with localcontext() as ctx:
        ctx.prec = 50
        x = _plug_root(2 * mu_p * speed / tau_y)
        expected = float(Decimal(2 * math.pi * tau_y * radius**2) * x)
    assert kern.couette_flow(speed, 0, law)[0] == pytest.approx(expected, rel=1e-12, abs=0)
