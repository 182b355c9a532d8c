description: >
  Stick-slip map of the default rig (3 km horizontal string, config/default.yaml): stick-slip
  severity and stick time over drive speed x static weight on bit, each case started on bottom
  from the static equilibrium with the drive's own speed loop, scored after the start-up.
  Run: drill-sim sweep config/sweeps/stick_slip_map.yaml --plot
base:
  config: ../default.yaml
duration: 30            # s simulated per case (about 7 periods of the 0.24 Hz first torsional mode)
score_from: 10          # s: the spin-up from rest and the first breakaway are not scored
axes:
  - {key: drive_rpm, range: [15, 150], count: 10}       # rev/min, the drive's speed command
  - {key: wob, range: [40.0e+3, 280.0e+3], count: 7}    # N, static WOB at t = 0 (through the hook load)
metrics: [severity, stick_fraction, stick_cycles, period_spectral, peak_ratio, bit_speed_mean, drive_speed_mean,
          wob_mean, tob_mean, rop_mean, mse]
plots:
  - kind: map
    x: drive_rpm
    y: wob
    metrics: [severity, stick_fraction]
    boundary: {metric: severity, level: 1.0}             # full stick-slip: the bit speed swings from 0 to 2x its mean
    title: "Stick-slip map of the default rig (3 km string, 30 s per case, scored over 10-30 s)"
