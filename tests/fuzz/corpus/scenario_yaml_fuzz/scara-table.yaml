# The thesis's SCARA experiment (THESIS-DIGEST.md §7): an ABB IRB 910SC on a 1.6 m x 0.8 m
# table, one 640x480 ToF camera (Basler-like, 57 x 43 degrees, 15 Hz) 1.55 m above the table
# looking straight down, and an operator standing at the long side of the table whose hands and
# forearms reach in over the table, into the robot's workspace, every few seconds.
name: scara-table
seed: 910
robot:
  model: ../robots/abb-irb910sc-3d.yaml
  base: {xyz: [0, 0, 0.95], rpy_deg: [0, 0, 0]}   # frame 0 (link 1 height) 0.20 m above the top
  initial: {q1: 0, q2: 0, q3: -0.05}
  cycle: {stations: [pick, place], move_s: 1.5, dwell_s: 0.5}
grid: {frame: base, origin: [-0.6, -0.7, -0.25], cell: 0.025, dims: [64, 64, 36]}
background:
  - {name: table_top, type: box, center: [0.3, 0, 0.73], size: [1.6, 0.8, 0.04], colour: [160, 120, 80]}
  - {name: leg_1, type: box, center: [-0.45, -0.35, 0.355], size: [0.05, 0.05, 0.71], colour: [90, 90, 90]}
  - {name: leg_2, type: box, center: [-0.45, 0.35, 0.355], size: [0.05, 0.05, 0.71], colour: [90, 90, 90]}
  - {name: leg_3, type: box, center: [1.05, -0.35, 0.355], size: [0.05, 0.05, 0.71], colour: [90, 90, 90]}
  - {name: leg_4, type: box, center: [1.05, 0.35, 0.355], size: [0.05, 0.05, 0.71], colour: [90, 90, 90]}
  - {name: floor, type: box, center: [0.3, 0, -0.05], size: [4, 4, 0.1], colour: [110, 110, 110]}
obstacles:
  - {name: parts_tray, type: box, center: [0.25, -0.3, 0.78], size: [0.2, 0.15, 0.06], colour: [40, 160, 40]}
  - {name: fixture, type: cylinder, center: [0.25, 0.3, 0.80], radius: 0.05, height: 0.10, colour: [200, 40, 40]}
zones:
  - {name: robot_cell, kind: robot_only, polygon: [[-0.4, -0.4], [0.05, -0.4], [0.05, 0.4], [-0.4, 0.4]]}
  - {name: table, kind: collaborative, polygon: [[0.05, -0.4], [1.1, -0.4], [1.1, 0.4], [0.05, 0.4]]}
  - {name: aisle, kind: human_only, polygon: [[-0.5, 0.4], [1.2, 0.4], [1.2, 1.5], [-0.5, 1.5]]}
stations:
  - {name: pick, joints: {q1: -70, q2: 40, q3: -0.15}}
  - {name: place, joints: {q1: 70, q2: -40, q3: -0.15}}
sensors:
  - {name: tof_top, type: tof, width: 640, height: 480, fx: 589, fy: 589, cu: 319.5, cv: 239.5,
     xyz: [0.3, 0.05, 2.3], rpy_deg: [180, 0, 0], rate_hz: 15, noise_m: 0.005, dropout: 0.01,
     max_range_m: 4.0}
people:
  - name: operator
    colour: [60, 90, 200]
    script:
      - {type: walk, waypoints: [[1.6, 1.4], [0.35, 0.72]], speed: 1.0, final_heading_deg: -90}
      - {type: reach, position: [0.35, 0.72], heading_deg: -90, period_s: 3.0, reach_s: 2.0,
         reach_max: 0.55, both_arms: true}
# The safety monitor's constants (scenarios/README.md); the rest are the defaults. ilot-sim renders
# the sensors between its joint samples, so on a loaded 2-core machine a joint state can be
# 50-80 ms old: its deadline is 150 ms here (a real controller's encoders: 3 control periods).
safety:
  joint_deadline_ms: 150
