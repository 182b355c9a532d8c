# The paper's field rig, calibrated: default.yaml with the values below fitted to the paper's figures
# by `drill-sim study paper --calibrate` (drill_sim/study/calibrate.py states the procedure).
# Command: drill-sim study paper --calibrate field --budget 12 --calibrate-duration 60 --write-configs config
# Date: 2026-12-21 22:08 UTC
# Evaluations: 12 of a budget of 12, each the rig's study sweeps at 60 s per case (scored from 30 s)
#
# Fitted (why these bounds: PARAMETERS in drill_sim/study/calibrate.py, or --field-fit in the command):
#   contact.stribeck_speed = 0.0617   (start 0.1, bounds [0.02, 0.5], log)
#   bit.rgd.wear_flat_length = 0.00825   (start 0.006, bounds [0.002, 0.012])
# Physical (not fitted): every other value, as the stock config has it.
#
# Objective 0.2902 (mean over the targets of the mean squared residual; 1 = at the tolerance); 3 of 4 targets pass at 60 s per case.
# Residuals per check (0 = the paper's value, |r| <= 1 within its tolerance; a trend or bound: 0 passes):
#   fig7_peak_ratio (target): FAIL; residuals -0.952, -0.645, -2.04, -0.479, -0.0493, 0.0316; ours 4.114, 3.613, 2.567, 2.413, 2.412, 2.411
#   fig7_ratio_falls (target): pass; residuals 0, 0, 0, 0, 0; ours [4.114, 3.613, 2.567, 2.413, 2.412, 2.411]
#   fig7_peak_rises: pass; residuals 0, 0, 0, 0, 0; ours [73.61, 129, 137.6, 179.5, 215.4, 258.3]
#   fig8_peak_flat (target): pass; residuals -0.579, -0.497, -0.149, 0.126, 0.451, 0.648; ours 109.7, 111.8, 120.4, 127.2, 135.3, 140.2
#   fig8_stick_rises (target): pass; residuals 0, 0, 0, 0, 0; ours [5.252, 8.159, 9.292, 9.697, 11.04, 13.66]
#   fig8_frequency_rises: FAIL; residuals 1.03, 1.04, 1.41, 1.02, 1.13; ours [4.175, 4.243, 4.353, 5.354, 5.409, 5.726]

material:
  youngs_modulus: 210000000000.0
  poisson_ratio: 0.3
  density: 7850.0
well:
  hole_diameter: 0.2159
  vertical_length: 2000.0
  gravity: 9.81
sections:
- name: drill_pipe
  length: 2700.0
  outer_diameter: 0.127
  inner_diameter: 0.076
- name: heavy_weight
  length: 150.0
  outer_diameter: 0.127
  inner_diameter: 0.0762
- name: collars
  length: 150.0
  outer_diameter: 0.1651
  inner_diameter: 0.0714
  stabilisers:
  - distance_from_bit: 10.0
    diameter: 0.2127
  - distance_from_bit: 40.0
    diameter: 0.2127
mesh:
  max_element_length: 10.0
mud:
  density: 1200.0
  flow_rate: 0.02
  skin_friction_coefficient: 0.005
  lateral_damping: 200.0
contact:
  wall_stiffness: 5000000.0
  wall_damping: 2000.0
  static_friction: 0.35
  kinetic_friction: 0.25
  presliding_displacement: 0.0002
  stribeck_speed: 0.0617
top_drive:
  inertia: 500.0
  max_torque: 60000.0
  speed_kp: 30000.0
  speed_ki: 150000.0
  mode: speed
  max_speed: 30.0
  initial_speed_cmd: 3.0
  initial_hook_load: 950000.0
  hook_load_rate: 50000.0
bit:
  law: rgd
  radius: 0.10795
  blades: 5
  mass: 100.0
  inertia: 0.5
  initial_standoff: 0.0
  stick_stiffness: 200000.0
  rgd:
    intrinsic_specific_energy: 80000000.0
    cutting_orientation: 0.7
    contact_strength: 60000000.0
    wear_flat_length: 0.00825
    friction: 0.6
    geometry_number: 1.0
    contact_ramp_depth: 0.0002
  velocity_weakening:
    static_friction: 0.8
    kinetic_friction: 0.5
    stribeck_speed: 1.0
    rock_stiffness: 500000000.0
    drillability: 5.0e-08
damping:
  mass_coefficient: 0.01
  stiffness_coefficient: 0.0002
solver:
  time_step: 0.002
  integrator: hht
  hht_alpha: -0.05
  tolerance: 1.0e-05
  max_iterations: 30
output:
  rate: 100.0
  stations: 5
  stick_speed: 0.1
