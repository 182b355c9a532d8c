"""The exact stick-slip cycle of a torsional pendulum (a closed-form check, docs/model.md §24).

A short stiff pipe (torsional stiffness k = GI_p/L) turned at constant speed Ω at the top,
carrying a large bit inertia J on Coulomb friction (static torque T_s, kinetic T_k). In slip,
the twist beyond the kinetic equilibrium y = Ωt - φ - T_k/k obeys ÿ = -ω²y, ω² = k/J, from
y₀ = (T_s - T_k)/k with ẏ₀ = Ω. Hence, with A = sqrt(y₀² + (Ω/ω)²):

    peak bit speed  Ω + ωA
    slip duration   (π + 2 arcsin(Ω/(ωA))) / ω
    stick duration  2 y₀ / Ω        (the twist winds back up from -y₀ to y₀)

The FE string adds its own small inertia (J_pipe/J = 0.9 %, folded in as J + J_pipe/3), the
stick spring's compliance (k/k_b = 2e-4) and its own torsional and axial waves, launched at
every stick/slip transition (the lumped pendulum has none). Observed: peak 0.1 %, slip 0.5 %,
stick 2.5 % from the closed form. Tolerance: 3 % on each quantity.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from drill_sim.analysis import metrics
from drill_sim.physics.sections import Section
from drill_sim.stepping.simulator import Simulator

TOLERANCE = 0.03
SPEED = 1.0  # Ω [rad/s]
BIT_INERTIA = 2000.0
MU_STATIC, MU_KINETIC = 0.9, 0.3


def test_fe_string_reproduces_the_exact_torsional_pendulum_cycle(make_uniform_string) -> None:
    length = 100.0
    cfg = make_uniform_string(
        length,
        well={"gravity": 9.81, "vertical_length": 200.0},
        contact={"static_friction": 0.0, "kinetic_friction": 0.0},
        top_drive={"initial_hook_load": 25e3, "initial_speed_cmd": SPEED, "speed_kp": 1e7, "speed_ki": 1e8,
                   "max_torque": 1e6},
        bit={"law": "velocity_weakening", "inertia": BIT_INERTIA, "stick_stiffness": 1e8,
             "velocity_weakening": {"static_friction": MU_STATIC, "kinetic_friction": MU_KINETIC,
                                    "stribeck_speed": 1e-3, "drillability": 0.0}},
        # stiffness-proportional damping quiets the pipe's own waves (16 Hz torsional, 26 Hz axial,
        # damping ratio ~5 %) and costs the 0.5 Hz pendulum only 0.15 % (it keeps sticking)
        damping={"mass_coefficient": 0.0, "stiffness_coefficient": 1e-3},
    )
    sim = Simulator(cfg)
    wob = sim.equilibrium.wob
    pipe = Section(0.127, 0.076, 210e9, 0.3, 7850.0)
    k = pipe.torsional_stiffness / length
    inertia = BIT_INERTIA + pipe.polar_inertia_per_length * length / 3.0
    omega = math.sqrt(k / inertia)
    torque_per_mu = 0.5 * cfg.bit.rgd.geometry_number * cfg.bit.radius * wob  # T = ½γaWμ
    y0 = torque_per_mu * (MU_STATIC - MU_KINETIC) / k
    amplitude = math.hypot(y0, SPEED / omega)
    expected_peak = SPEED + omega * amplitude
    expected_slip = (math.pi + 2 * math.asin(SPEED / (omega * amplitude))) / omega
    expected_stick = 2 * y0 / SPEED

    times, speeds = [], []
    while sim.time < 30.0:
        sim.advance(0.002)
        out = sim.outputs()
        times.append(out.time)
        speeds.append(out.bit_speed)
    t, w = np.array(times), np.array(speeds)
    settled = t > 10.0
    intervals = metrics.stick_intervals(t[settled], w[settled], threshold=0.01 * SPEED)[1:-1]  # whole phases
    sticks = intervals[:, 1] - intervals[:, 0]
    slips = intervals[1:, 0] - intervals[:-1, 1]
    assert len(sticks) >= 3
    assert w[settled].max() == pytest.approx(expected_peak, rel=TOLERANCE)
    assert np.median(sticks) == pytest.approx(expected_stick, rel=TOLERANCE)
    assert np.median(slips) == pytest.approx(expected_slip, rel=TOLERANCE)
