description: >
  Stick-slip-prone low-rpm on-bottom drilling: the default rig with the horizontal drill pipe
  shortened to 1200 m (1.5 km string, first torsional mode 0.44 Hz), top drive at 3 rad/s
  (29 rpm). With the stiff drive loop the bit sticks for ~3 s of the 20 s scored and slips to
  over twice the drive speed.
config: default.yaml
set: [sections.0.length=1200]
duration: 30
score_from: 10          # the wind-up from rest and the first breakaway are not scored
commands:
  - {time: 0, top_drive_speed: 3.0}
