# The paper's laboratory rig, by similarity with the field rig (config/default.yaml).
#
# The paper scales every length by c_l = 1:10, "such as the inside and outside diameter and
# length of the drillstring" (§4.1), so the lab string is the field string's 3000 m at 1:10:
# 300 m of 14/8 mm polymer pipe, meshed as the field string is (10 m elements at 1:10). The
# paper does not give its apparatus's length; an earlier version of this config used a 10 m
# tube, which made the string 30 times stiffer in torsion than similarity allows (0.287 against
# 0.0096 N·m/rad): it wound through the end piece's friction in 21 ms and never stuck for the
# paper's 0.2 s and more. The similarity sets every other parameter too, so that a lab run and
# a field run share the dimensionless numbers of the cross-section, the bit-rock law and the
# contact:
#
#   lengths      c_l = 1/10                      (string length, element length, ℓ, d_f, s_0, a, D_h ...)
#   stresses     c_E = E_lab/E_field = 2.3 GPa / 210 GPa ≈ 0.011   (ε, σ, k_im, wall stiffness per metre)
#   forces       c_F = c_E c_l² = 1/9130         (hook load, WOB)
#   densities    c_ρ = 1100 / 7850 = 0.140
#   time         c_t = c_l sqrt(c_ρ / c_E) = 0.357  (dynamic similarity: same wave transit per length)
#   derived      torque c_F c_l = 1.095e-5; mass c_ρ c_l³ = 1.40e-4; rotary inertia c_ρ c_l⁵ = 1.40e-6;
#                speed 1/c_t = 2.80; damping per metre c_E c_t = 3.93e-3; flow rate c_l³/c_t = 2.80e-3
#
# Not similar, and cannot be in a lab: gravity (g is the same, so the buoyed weight per metre
# scales with c_ρ c_l² = 1.4e-3, not c_F/c_l = 1.1e-3) and the mud (water, ρ_f = 1000, instead of
# c_ρ·1200 = 168 kg/m³). In water this pipe is almost neutrally buoyant (0.102 N/m), so its wall
# contact forces are small.
#
# Axial load: the rig applies 0.5-2.5 kgf. The vertical part is a lumped weight here, so
# vertical_length is chosen for W_v = 30.5 N (3.1 kgf, from build_model(cfg).vertical_weight =
# 0.1017 N/m · 300 m), above that range, and the hook takes W_v - 14.7 N so that the force on
# the top of the horizontal string is 1.5 kgf = 14.7 N.

material:
  youngs_modulus: 2.3e+9          # E [Pa], the lab pipe's polymer (c_E = 0.011)
  poisson_ratio: 0.35             # ν [-], typical of a polymer (not a similarity quantity)
  density: 1100.0                 # ρ_s [kg/m³]

well:
  hole_diameter: 0.0216           # D_h [m], bore of the plexiglass tube (field 0.2159 · c_l)
  vertical_length: 300.0          # L_v [m]; W_v = 0.1017 N/m · 300 m = 30.5 N (3.1 kgf)
  gravity: 9.81                   # g [m/s²] (not scaled)

sections:
  - name: lab_pipe
    length: 300.0                 # [m] = 3000 m · c_l (default.yaml's horizontal string)
    outer_diameter: 0.014         # [m] (field 0.127 · c_l = 0.0127; the lab's stock pipe is 14 mm)
    inner_diameter: 0.008         # [m] (field 0.076 · c_l = 0.0076)

mesh:
  max_element_length: 1.0         # l_max [m] = 10 m · c_l: 300 elements, as the field rig

mud:                              # water
  density: 1000.0                 # ρ_f [kg/m³]
  flow_rate: 5.6e-5               # Q [m³/s] = 0.02 · c_l³/c_t (3.4 L/min)
  skin_friction_coefficient: 0.005  # C_f [-], dimensionless: unchanged
  lateral_damping: 0.785          # c_f [N·s/m²] = 200 · c_E c_t

contact:
  wall_stiffness: 5.5e+4          # k_im [N/m²] = 5e6 · c_E
  wall_damping: 7.85              # c_im [N·s/m²] = 2000 · c_E c_t
  static_friction: 0.35           # μ_s [-], unchanged (polymer on plexiglass in water)
  kinetic_friction: 0.25          # μ_k [-], unchanged
  presliding_displacement: 2.0e-5 # s_0 [m] = 2e-4 · c_l

top_drive:
  inertia: 7.0e-4                 # J_td [kg·m²] = 500 · c_ρ c_l⁵
  max_torque: 0.657               # T_max [N·m] = 60e3 · c_F c_l
  speed_kp: 0.117                 # K_p [N·m·s/rad] = 3e4 · c_F c_l c_t
  speed_ki: 1.643                 # K_i [N·m/rad] = 1.5e5 · c_F c_l
  mode: speed
  max_speed: 84.0                 # ω_max [rad/s] = 30 / c_t
  initial_speed_cmd: 10.47        # ω_cmd,0 [rad/s]: 100 rpm, the paper's lowest lab speed (Table 3)
  initial_hook_load: 15.81        # HL_0 [N] = W_v - 14.7 N: top force 1.5 kgf
  hook_load_rate: 15.3            # dHL/dt [N/s] = 50e3 · c_F / c_t

bit:
  # The lab "bit" is an end piece pressed against the loading system's plate, which measures
  # the axial force (paper §4.1): friction, not cutting. So the lab uses the velocity-weakening
  # law with no penetration (drillability 0) and the plate's spring as rock stiffness; the RGD
  # values below are the similarity-scaled field values, for studies that want them.
  law: velocity_weakening
  radius: 0.010795                # a [m] = 0.10795 · c_l
  blades: 5                       # n_b [-]
  mass: 0.2                       # m_b [kg]: the steel end piece and its sensor (the similar 0.014 kg
                                  # bit with 7e-7 kg·m² made the bit node needlessly stiff)
  inertia: 2.0e-5                 # J_b [kg·m²]: the end piece
  initial_standoff: 0.0           # h_0 [m]: start on bottom
  stick_stiffness: 2.19           # k_b [N·m/rad] = 2e5 · c_F c_l
  rgd:
    intrinsic_specific_energy: 8.8e+5   # ε [Pa] = 80e6 · c_E
    cutting_orientation: 0.7      # ζ [-], unchanged
    contact_strength: 6.6e+5      # σ [Pa] = 60e6 · c_E
    wear_flat_length: 6.0e-4      # ℓ [m] = 6e-3 · c_l
    friction: 0.6                 # μ [-], unchanged
    geometry_number: 1.0          # γ [-], unchanged
    contact_ramp_depth: 2.0e-5    # d_f [m] = 2e-4 · c_l
  velocity_weakening:             # used only with law: velocity_weakening
    static_friction: 0.8          # μ_sb [-], unchanged
    kinetic_friction: 0.5         # μ_kb [-], unchanged
    stribeck_speed: 2.8           # Ω_s [rad/s] = 1.0 / c_t
    rock_stiffness: 2.0e+4        # k_r [N/m]: the loading system's spring (the rock-similar 5.48e5 is stiffer)
    drillability: 0.0             # K_d [m/(N·rev)]: the plate is not drilled

damping:
  mass_coefficient: 0.028         # Θ₁ [1/s] = 0.01 / c_t
  stiffness_coefficient: 7.14e-5  # Θ₂ [s] = 2e-4 · c_t

solver:
  time_step: 5.0e-4               # Δt [s]
  integrator: hht
  hht_alpha: -0.05
  tolerance: 1.0e-5
  max_iterations: 30

output:
  rate: 200.0                     # f_out [Hz] (field 100 Hz / c_t = 280 Hz, rounded to whole steps)
  stations: 5
  stick_speed: 0.28               # Ω_stick [rad/s] = 0.1 / c_t
