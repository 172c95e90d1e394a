# Cluttered table around the ABB IRB 910SC (robots/abb-irb910sc-2d.yaml). Frame 0 of the SCARA is
# at the height of link 1; the table top is 0.40 m below it. Low objects (tops at -0.25..-0.12 m)
# are hit only by the quill; the tool points of the benchmark configurations (-110, 70) and
# (110, -70) degrees, (0.09, -0.44) and (0.09, 0.44) m, are kept clear; the tall post (top at 0.0 m) is also hit by link 1.
name: scara-clutter
frame: base
objects:
  - {name: tray,     type: box, center: [0.40, 0.02, -0.33], half: [0.06, 0.10, 0.07], rpy_deg: [0, 0, 20]}
  - {name: bin,      type: box, center: [0.28, 0.30, -0.30], half: [0.07, 0.05, 0.10]}
  - {name: can1,     type: cylinder, a: [0.45, -0.25, -0.40], b: [0.45, -0.25, -0.15], radius: 0.04}
  - {name: can2,     type: cylinder, a: [-0.20, 0.45, -0.40], b: [-0.20, 0.45, -0.20], radius: 0.05}
  - {name: feeder,   type: box, center: [0.22, -0.25, -0.31], half: [0.05, 0.06, 0.09], rpy_deg: [0, 0, -35]}
  - {name: post,     type: cylinder, a: [-0.30, -0.30, -0.40], b: [-0.30, -0.30, 0.0], radius: 0.04}
  - {name: ball,     type: sphere, center: [0.52, 0.22, -0.28], radius: 0.05}
