description: >
  Ramp through rotary speed on bottom (1.5 km string): hold 3 rad/s (stick-slip with a stiff
  drive), ramp to 10 rad/s over 10..30 s, hold.
config: default.yaml
set: [sections.0.length=1200]
duration: 40
score_from: 10
commands:
  - {time: 0, top_drive_speed: 3.0}
  - {time: 10, top_drive_speed: 3.0}
  - {time: 30, top_drive_speed: 10.0, ramp: true}
