# The paper's lab rig, calibrated: lab_scale.yaml with the values below fitted to the paper's figures
# by `drill-sim study paper --calibrate` (drill_sim/study/calibrate.py states the procedure).
# Command: drill-sim study paper --calibrate lab --budget 8 --write-configs config
# Date: 2026-12-21 12:46 UTC
# Evaluations: 8 of a budget of 8, each the rig's study sweeps at 20 s per case (scored from 10 s)
#
# Fitted (why these bounds: PARAMETERS in drill_sim/study/calibrate.py, or --lab-fit in the command):
#   bit.velocity_weakening.kinetic_friction = 0.386   (start 0.5, bounds [0.2, 0.7])
#   bit.velocity_weakening.stribeck_speed = 2.09   (start 2.8, bounds [0.3, 10], log)
#   damping.stiffness_coefficient = 0.000208   (start 7.14e-05, bounds [3e-05, 0.001], log)
# Physical (not fitted): every other value, as the stock config has it.
#
# Objective 0.07215 (mean over the targets of the mean squared residual; 1 = at the tolerance); 4 of 4 targets pass at 20 s per case.
# Residuals per check (0 = the paper's value, |r| <= 1 within its tolerance; a trend or bound: 0 passes):
#   fig12_real_sticks (target): pass; residuals 0; ours 0.5192
#   fig12_fades (target): pass; residuals 0; ours 0.2948
#   fig13_ratio_falls: FAIL; residuals 0, 1.16; ours [3.449, 1.099, 1.252]
#   fig13_peak_rises: FAIL; residuals 1.95, 0; ours [345, 219.5, 230]
#   fig14_peak_flat: FAIL; residuals -1.03, -0.243, 1.27; ours 219.5, 262.7, 346.2
#   fig15_stick_time (target): pass; residuals -0.474, -0.214, 0.771; ours 10.41, 13.02, 16.51
#   fig15_stick_rises (target): pass; residuals 0, 0; ours [10.41, 13.02, 16.51]

material:
  youngs_modulus: 2300000000.0
  poisson_ratio: 0.35
  density: 1100.0
well:
  hole_diameter: 0.0216
  vertical_length: 300.0
  gravity: 9.81
sections:
- name: lab_pipe
  length: 300.0
  outer_diameter: 0.014
  inner_diameter: 0.008
mesh:
  max_element_length: 1.0
mud:
  density: 1000.0
  flow_rate: 5.6e-05
  skin_friction_coefficient: 0.005
  lateral_damping: 0.785
contact:
  wall_stiffness: 55000.0
  wall_damping: 7.85
  static_friction: 0.35
  kinetic_friction: 0.25
  presliding_displacement: 2.0e-05
top_drive:
  inertia: 0.0007
  max_torque: 0.657
  speed_kp: 0.117
  speed_ki: 1.643
  mode: speed
  max_speed: 84.0
  initial_speed_cmd: 10.47
  initial_hook_load: 15.81
  hook_load_rate: 15.3
bit:
  law: velocity_weakening
  radius: 0.010795
  blades: 5
  mass: 0.2
  inertia: 2.0e-05
  initial_standoff: 0.0
  stick_stiffness: 2.19
  rgd:
    intrinsic_specific_energy: 880000.0
    cutting_orientation: 0.7
    contact_strength: 660000.0
    wear_flat_length: 0.0006
    friction: 0.6
    geometry_number: 1.0
    contact_ramp_depth: 2.0e-05
  velocity_weakening:
    static_friction: 0.8
    kinetic_friction: 0.386
    stribeck_speed: 2.09
    rock_stiffness: 20000.0
    drillability: 0.0
damping:
  mass_coefficient: 0.028
  stiffness_coefficient: 0.000208
solver:
  time_step: 0.0005
  integrator: hht
  hht_alpha: -0.05
  tolerance: 1.0e-05
  max_iterations: 30
output:
  rate: 200.0
  stations: 5
  stick_speed: 0.28
