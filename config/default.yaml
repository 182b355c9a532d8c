# The default field rig, written out in full: every value is drill_sim/config.py's default
# except the two stabilisers and initial_speed_cmd (3.0 rad/s ≈ 29 rpm, low enough to show
# stick-slip). SI units throughout. A 3000 m horizontal string (2700 m drill pipe, 150 m
# heavy-weight, 150 m collars) in an 8½ in hole, below a 2000 m vertical part lumped as a weight.
# Regenerate the key list with `drill-sim params`.

material:
  youngs_modulus: 210.0e+9        # E [Pa], steel
  poisson_ratio: 0.3              # ν [-]
  density: 7850.0                 # ρ_s [kg/m³]

well:
  hole_diameter: 0.2159           # D_h [m] (8½ in)
  vertical_length: 2000.0         # L_v [m]; its buoyed weight W_v ≈ 1.06 MN pushes the string
  gravity: 9.81                   # g [m/s²]

sections:                         # from the top of the horizontal section to the bit
  - name: drill_pipe
    length: 2700.0                # [m]
    outer_diameter: 0.127         # [m] (5 in)
    inner_diameter: 0.076         # [m]
  - name: heavy_weight
    length: 150.0                 # [m]
    outer_diameter: 0.127         # [m]
    inner_diameter: 0.0762        # [m]
  - name: collars
    length: 150.0                 # [m]
    outer_diameter: 0.1651        # [m] (6½ in)
    inner_diameter: 0.0714        # [m]
    stabilisers:
      - distance_from_bit: 10.0   # x_s [m], near-bit stabiliser
        diameter: 0.2127          # D_s [m] (1/8 in under gauge)
      - distance_from_bit: 40.0   # x_s [m], string stabiliser
        diameter: 0.2127          # D_s [m]

mesh:
  max_element_length: 10.0        # l_max [m]

mud:
  density: 1200.0                 # ρ_f [kg/m³]
  flow_rate: 0.02                 # Q [m³/s] (≈ 320 gal/min)
  skin_friction_coefficient: 0.005  # C_f [-], Fanning, annular flow on the pipe
  lateral_damping: 200.0          # c_f [N·s/m²] per metre of pipe

contact:
  wall_stiffness: 5.0e+6          # k_im [N/m²] per metre of pipe
  wall_damping: 2000.0            # c_im [N·s/m²] per metre, while penetrating
  static_friction: 0.35           # μ_s [-]
  kinetic_friction: 0.25          # μ_k [-]
  presliding_displacement: 2.0e-4 # s_0 [m], sets the stick spring k_t = μ_s w_b / s_0

top_drive:
  inertia: 500.0                  # J_td [kg·m²]
  max_torque: 60000.0             # T_max [N·m]
  speed_kp: 30000.0               # K_p [N·m·s/rad]
  speed_ki: 150000.0              # K_i [N·m/rad]
  mode: speed                     # speed (PI loop on the speed command) or torque
  max_speed: 30.0                 # ω_max [rad/s]
  initial_speed_cmd: 3.0          # ω_cmd,0 [rad/s] (≈ 29 rpm)
  initial_hook_load: 950000.0     # HL_0 [N]; initial WOB ≈ W_v - HL_0 ≈ 110 kN plus flow drag
  hook_load_rate: 50000.0         # dHL/dt [N/s]

bit:
  law: rgd                        # rgd (Richard-Germay-Detournay) or velocity_weakening
  radius: 0.10795                 # a [m]
  blades: 5                       # n_b [-]
  mass: 100.0                     # m_b [kg]
  inertia: 0.5                    # J_b [kg·m²]
  initial_standoff: 0.0           # h_0 [m]; 0 = start on bottom
  stick_stiffness: 200000.0       # k_b [N·m/rad]
  rgd:
    intrinsic_specific_energy: 80.0e+6  # ε [Pa]
    cutting_orientation: 0.7      # ζ [-]
    contact_strength: 60.0e+6     # σ [Pa]
    wear_flat_length: 0.006       # ℓ [m]
    friction: 0.6                 # μ [-]
    geometry_number: 1.0          # γ [-]
    contact_ramp_depth: 2.0e-4    # d_f [m]
  velocity_weakening:             # used only with law: velocity_weakening
    static_friction: 0.8          # μ_sb [-]
    kinetic_friction: 0.5         # μ_kb [-]
    stribeck_speed: 1.0           # Ω_s [rad/s]
    rock_stiffness: 5.0e+8        # k_r [N/m]
    drillability: 5.0e-8          # K_d [m/(N·rev)]

damping:                          # Rayleigh C = Θ₁ M + Θ₂ K
  mass_coefficient: 0.01          # Θ₁ [1/s]
  stiffness_coefficient: 2.0e-4   # Θ₂ [s]

solver:
  time_step: 0.002                # Δt [s]: halving it changes the stick-slip period by 0.1 %, the peak by 0.6 %
  integrator: hht                 # hht or newmark
  hht_alpha: -0.05                # α [-], in [-1/3, 0]
  tolerance: 1.0e-5               # relative Newton residual
  max_iterations: 30

output:
  rate: 100.0                     # f_out [Hz]
  stations: 5                     # lateral sensor stations along the string
  stick_speed: 0.1                # Ω_stick [rad/s], bit counts as stuck below this
