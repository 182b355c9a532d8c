description: >
  Harder rock mid-run at 6 rad/s (1.5 km string): at 15 s the intrinsic specific energy and
  the contact strength double (a parameter change on the running node, bit.rgd.*).
config: default.yaml
set: [sections.0.length=1200]
duration: 30
score_from: 5
commands:
  - {time: 0, top_drive_speed: 6.0}
formation:
  - {time: 15, set: {bit.rgd.intrinsic_specific_energy: 1.6e+8, bit.rgd.contact_strength: 1.2e+8}}
