description: >
  Stick-slip controllers scored over friction and rock uncertainty: stiff_pi (the drive's own
  gains), soft_torque and ztorque on the stick-slip scenario (1.5 km string, 3 rad/s), each on
  the same 50 Latin-hypercube samples of wall friction and rock strength.
  Run: drill-sim sweep config/sweeps/controllers_uncertainty.yaml --plot
base:
  scenario: ../scenarios/stick_slip.yaml    # 30 s, scored from 10 s, setpoint 3 rad/s
sampling: {method: lhs, samples: 50, seed: 1}
axes:
  - {key: controller, values: [stiff_pi, soft_torque, ztorque]}
  - {key: contact.kinetic_friction, range: [0.15, 0.35]}                       # μ_k (μ_s stays 0.35)
  - {key: bit.rgd.intrinsic_specific_energy, range: [40.0e+6, 160.0e+6], scale: log}   # ε [Pa]
  - {key: bit.rgd.contact_strength, range: [30.0e+6, 120.0e+6], scale: log}            # σ [Pa]
metrics: [severity, stick_fraction, stick_time, stick_cycles, peak_ratio, rop_mean, surface_torque_peak, mse]
plots:
  - {kind: box, by: controller, metrics: [severity, stick_fraction],
     title: "Controllers over friction and rock uncertainty (stick-slip scenario, 50 LHS samples each)"}
