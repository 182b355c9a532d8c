# Measurable state of the simulated drilling rig at one output sample.
# All quantities SI unless the field name says otherwise (bit_rpm).

# Bit-rock regime (Richard-Germay-Detournay bit law).
uint8 REGIME_OFF_BOTTOM=0  # depth of cut <= 0: no bit forces
uint8 REGIME_CUTTING=1     # bit turning, depth of cut > 0: cutting + wear flats
uint8 REGIME_STICK=2       # bit at rest, depth of cut > 0: held by the bit capacity
uint8 REGIME_SLIDING=3     # bit turning, depth of cut = 0: wear-flat friction only

std_msgs/Header header      # stamp = SIMULATED time of the sample; frame_id unused ("")
float64 bit_speed           # bit angular speed Omega_b [rad/s]
float64 bit_rpm             # bit angular speed [rev/min]
float64 wob                 # weight on bit, compressive positive [N]
float64 tob                 # torque on bit, resisting rotation positive [N*m]
float64 surface_torque      # torque in the string just below the top drive [N*m]
float64 top_drive_speed     # top-drive angular speed [rad/s]
float64 top_drive_speed_cmd # top-drive speed command in force [rad/s]
float64 motor_torque        # motor torque applied to the top-drive inertia [N*m]
float64 hook_load           # hook load in force [N]
float64 depth_of_cut        # depth of cut per revolution d [m]
float64 rop                 # rate of penetration [m/s]
float64 bit_depth           # bit position along the hole (drilled length) [m]
uint8 regime                # one of the REGIME_* constants above
bool stuck                  # true while |Omega_b| is below the stick threshold
