"""The physics kernels against their slow, clear Python twins."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drill_sim import config
from drill_sim.controllers.pi import PI
from drill_sim.physics import _kernels as kern
from drill_sim.physics import bundles as pb
from drill_sim.physics import elements
from drill_sim.physics.dofs import TX, U
from drill_sim.physics.model import build_model

finite = st.floats(-1e3, 1e3, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(length=st.floats(0.5, 50.0), a=st.lists(finite, min_size=4, max_size=4))
def test_geometric_product_equals_the_element_matrix(length: float, a: list[float]) -> None:
    """The kernel's unrolled K̂_g a is planar_geometric_stiffness(l) @ a (to rounding)."""
    out = np.empty(4)
    kern.geometric_product(length, *a, out)
    expected = elements.planar_geometric_stiffness(length) @ np.asarray(a)
    np.testing.assert_allclose(out, expected, rtol=1e-12, atol=1e-12 * (np.abs(expected).max() + 1.0))


def _drive_setup(kp: float, ki: float, max_torque: float):
    cfg = config.load(None, ["sections.0.length=100", f"top_drive.speed_kp={kp}", f"top_drive.speed_ki={ki}",
                             f"top_drive.max_torque={max_torque}"])
    model = build_model(cfg)
    params = pb.parameters(cfg, model)
    return model, params


@pytest.mark.parametrize("kp, ki, max_torque", [(3e4, 1.5e5, 4e4), (500.0, 2e3, 1e3)])
def test_drive_loop_equals_the_controller_pi(kp: float, ki: float, max_torque: float) -> None:
    """The kernel's speed loop and controllers.pi.PI give the same torque and integral, saturation included."""
    model, params = _drive_setup(kp, ki, max_torque)
    committed, trial = pb.new_step_state(model), pb.new_step_state(model)
    cmd = pb.new_commands()
    cmd[pb.C_MODE] = pb.MODE_SPEED
    pi = PI(kp, ki, max_torque)
    rng = np.random.default_rng(7)
    dt = 1e-3
    saturated = 0
    for _ in range(2000):
        cmd[pb.C_SPEED] = rng.uniform(0.0, 20.0)
        v = np.zeros(model.n_dof)
        v[TX] = rng.uniform(-5.0, 25.0)
        trial.g[:] = 0.0
        kern.drive_forces(v, dt, params, cmd, committed, trial)
        torque = pi(cmd[pb.C_SPEED] - v[TX], dt)
        assert trial.drive[pb.D_MOTOR] == pytest.approx(torque, rel=1e-12, abs=1e-9)
        assert trial.drive[pb.D_INTEGRAL] == pytest.approx(pi.integral, rel=1e-12, abs=1e-12)
        assert trial.g[TX] == -trial.drive[pb.D_MOTOR]
        saturated += abs(torque) == max_torque
        committed.drive[:] = trial.drive
    assert 0 < saturated < 2000  # both branches were exercised


def test_drive_pushes_with_the_vertical_weight_less_the_hook_load() -> None:
    model, params = _drive_setup(3e4, 1.5e5, 4e4)
    committed, trial = pb.new_step_state(model), pb.new_step_state(model)
    cmd = pb.new_commands()
    cmd[pb.C_HOOK] = 0.25 * params.drive.vertical_weight
    kern.drive_forces(np.zeros(model.n_dof), 1e-3, params, cmd, committed, trial)
    assert trial.g[U] == pytest.approx(-0.75 * params.drive.vertical_weight)
