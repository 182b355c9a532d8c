# Lateral motion at all sensor stations at one output sample.

std_msgs/Header header      # stamp = SIMULATED time of the sample; frame_id unused ("")
LateralStation[] stations   # one entry per station, ordered from the top of the string
