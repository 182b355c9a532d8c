# Lateral motion of the drillstring at one sensor station.

float64 axial_position  # position of the station along the string, from the top [m]
float64 y               # vertical displacement of the pipe centre, up positive [m]
float64 z               # horizontal displacement across the hole [m]
float64 radial          # radial displacement sqrt(y^2 + z^2) [m]
float64 contact_force   # wall normal (contact) force on the station's node [N]
