# Rotary-speed ramp for config/default.yaml: hold 30 rpm (stick-slip), ramp up to 120 rpm,
# where the string should drill smoothly, hold, then back down. Times are simulated seconds.
commands:
  - {time: 0, top_drive_rpm: 30, hook_load: 950000}
  - {time: 20, top_drive_rpm: 30}
  - {time: 50, top_drive_rpm: 120, ramp: true}   # linear 30 -> 120 rpm over 20..50 s
  - {time: 80, top_drive_rpm: 120}
  - {time: 100, top_drive_rpm: 60, ramp: true}   # and down to 60 rpm over 80..100 s
