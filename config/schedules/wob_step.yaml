# WOB steps at constant rotary speed for config/default.yaml (W_v ≈ 1.06 MN): the force pushing
# the string is W_v - hook load, so lowering the hook load by 30 kN raises the WOB by about that
# much once the string has followed (the hook load itself moves at top_drive.hook_load_rate).
commands:
  - {time: 0, top_drive_speed: 6.0, hook_load: 950000}   # ≈ 110 kN on the bit
  - {time: 20, hook_load: 920000}                        # ≈ 140 kN
  - {time: 40, hook_load: 890000}                        # ≈ 170 kN
  - {time: 60, hook_load: 950000}                        # back to ≈ 110 kN
