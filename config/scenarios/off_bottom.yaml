description: >
  Off-bottom rotation at 6 rad/s (1.5 km string): the bit starts 0.5 m off bottom, so only
  wall friction loads the string; no ROP.
config: default.yaml
set: [sections.0.length=1200, bit.initial_standoff=0.5]
duration: 20
score_from: 5
commands:
  - {time: 0, top_drive_speed: 6.0}
