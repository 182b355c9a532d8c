# The paper's lab rig, calibrated: lab_scale.yaml with the values below fitted to the paper's figures
# by `drill-sim study paper --calibrate` (drill_sim/study/calibrate.py states the procedure).
# Command: drill-sim study paper --calibrate lab --budget 8 --write-configs config
# Date: 2026-12-16 22:41 UTC
# Evaluations: 8 of a budget of 8, each the rig's study sweeps at 20 s per case (scored from 10 s)
#
# Fitted (why these bounds: PARAMETERS in drill_sim/study/calibrate.py, or --lab-fit in the command):
#   bit.velocity_weakening.kinetic_friction = 0.611   (start 0.5, bounds [0.2, 0.7])
#   bit.velocity_weakening.stribeck_speed = 5.02   (start 2.8, bounds [0.3, 10], log)
#   damping.stiffness_coefficient = 0.000156   (start 7.14e-05, bounds [3e-05, 0.001], log)
# Physical (not fitted): every other value, as the stock config has it.
#
# Objective 6.511 (mean over the targets of the mean squared residual; 1 = at the tolerance); 1 of 4 targets pass at 20 s per case.
# Residuals per check (0 = the paper's value, |r| <= 1 within its tolerance; a trend or bound: 0 passes):
#   fig12_real_sticks (target): FAIL; residuals 2; ours 0
#   fig12_fades (target): pass; residuals 0; ours 5.525e-05
#   fig13_ratio_falls: pass; residuals 0, 0; ours [2.192, 2.068, 1]
#   fig13_peak_rises: FAIL; residuals 0, 1.73; ours [219.2, 413.7, 300]
#   fig14_peak_flat: pass; residuals -0.331, -0.0084, 0.34; ours 204, 218.1, 233.3
#   fig15_stick_time (target): FAIL; residuals -3.82, -4.44, -4.58; ours 2.708, 1.52, 1.196
#   fig15_stick_rises (target): FAIL; residuals 2.31, 1.36; ours [2.708, 1.52, 1.196]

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
  length: 10.0
  outer_diameter: 0.014
  inner_diameter: 0.008
mesh:
  max_element_length: 0.1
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
    kinetic_friction: 0.611
    stribeck_speed: 5.02
    rock_stiffness: 20000.0
    drillability: 0.0
damping:
  mass_coefficient: 0.028
  stiffness_coefficient: 0.000156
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
