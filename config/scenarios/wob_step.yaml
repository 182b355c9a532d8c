description: >
  WOB step at 6 rad/s (1.5 km string): the hook load drops by 30 kN at 15 s (about 30 kN
  more on the bit once the string follows at the 50 kN/s hook-load rate).
config: default.yaml
set: [sections.0.length=1200]
duration: 30
score_from: 5
commands:
  - {time: 0, top_drive_speed: 6.0}
  - {time: 15, hook_load: 920000}
