# The thesis's Baxter experiment (THESIS-DIGEST.md §2, §7): Baxter's right arm beside a table in
# front of the robot, a person walking in and standing on the far side of the table facing the
# robot, reaching over the table twice, then wandering on the operator's side; a 2-D LiDAR at
# 20 cm in front of the robot's pedestal, two 640x480 ToF cameras high behind the robot looking at
# the collaborative zone from both sides, and a 320x240 one high on the far left corner looking
# back at the arm (what the arm hides from the other two: blockers bench, `ilot-bench blockers`).
# Robot-centred thesis grid: 81 x 81 x 61 cells of 2.5 cm about the right arm's base frame (no
# `grid` section: the robot's reference_grid, the Baxter LUT's grid), so the base-frame grid
# covers the near half of the table; the operator stands at its far right corner (as seen from
# the robot), in front of the arm, inside the grid.
name: baxter-table
seed: 2019
robot:
  model: ../robots/baxter-right.yaml
  base: {xyz: [0.06, -0.26, 0.93], rpy_deg: [0, 0, -45]}   # right arm mount on the torso
  initial: {S0: 32, S1: 39, E0: 2, E1: 81, W0: 0, W1: 40, W2: 0}   # parked at right_bin
  cycle: {stations: [left_bin, right_bin], move_s: 2.5, dwell_s: 1.0}
background:
  - {name: floor, type: box, center: [1.0, 0, -0.05], size: [8, 8, 0.1], colour: [110, 110, 110]}
  - {name: wall, type: box, center: [3.6, 0, 1.2], size: [0.2, 8, 2.4], colour: [190, 190, 170]}
  - {name: pedestal, type: cylinder, center: [0.0, 0, 0.4], radius: 0.2, height: 0.8, colour: [60, 60, 60], robot_body: true}
  - {name: torso, type: box, center: [-0.05, 0, 1.1], size: [0.3, 0.35, 0.6], colour: [200, 30, 30], robot_body: true}
  - {name: head, type: sphere, center: [0.0, 0, 1.55], radius: 0.12, colour: [40, 40, 40], robot_body: true}
  - {name: left_arm_parked, type: capsule, a: [0.06, 0.26, 0.93], b: [0.2, 0.35, 0.55], radius: 0.07, colour: [200, 30, 30], robot_body: true}
  - {name: table_top, type: box, center: [1.0, 0, 0.73], size: [0.6, 1.0, 0.04], colour: [150, 100, 60]}
  - {name: table_leg_1, type: cylinder, center: [0.73, -0.47, 0.355], radius: 0.025, height: 0.71, colour: [90, 90, 90]}
  - {name: table_leg_2, type: cylinder, center: [0.73, 0.47, 0.355], radius: 0.025, height: 0.71, colour: [90, 90, 90]}
  - {name: table_leg_3, type: cylinder, center: [1.27, -0.47, 0.355], radius: 0.025, height: 0.71, colour: [90, 90, 90]}
  - {name: table_leg_4, type: cylinder, center: [1.27, 0.47, 0.355], radius: 0.025, height: 0.71, colour: [90, 90, 90]}
obstacles:
  - {name: box_a, type: box, center: [0.95, 0.3, 0.83], size: [0.16, 0.16, 0.16], colour: [200, 40, 40]}
  - {name: box_b, type: box, center: [0.9, -0.3, 0.79], size: [0.2, 0.12, 0.08], colour: [40, 160, 40]}
zones:
  - {name: robot_side, kind: robot_only, polygon: [[-0.4, -1.0], [0.45, -1.0], [0.45, 1.0], [-0.4, 1.0]]}
  - {name: table, kind: collaborative, polygon: [[0.45, -1.0], [1.5, -1.0], [1.5, 1.0], [0.45, 1.0]]}
  - {name: operator_side, kind: human_only, polygon: [[1.5, -1.5], [3.4, -1.5], [3.4, 1.5], [1.5, 1.5]]}
stations:
  # The cycle's bins over the near half of the table, in both cameras' view (issue 14): the wrist
  # centre 0.43 m above the table top (the LUT's wrist envelope, a 0.30 m sphere, stays clear of
  # it; the hand 15-20 cm above it), reached along a straight 10 cm line down.
  - {name: left_bin, kind: place, joints: {S0: 55, S1: 53, E0: 11, E1: 68, W1: 40},
     approach: {direction: [0, 0, -1], distance_m: 0.10}}
  - {name: right_bin, kind: pick, joints: {S0: 32, S1: 39, E0: 2, E1: 81, W1: 40},
     approach: {direction: [0, 0, -1], distance_m: 0.10}}
sensors:
  - {name: lidar, type: lidar, xy: [0.3, 0.0], height: 0.20, yaw_deg: 0, angle_min_deg: -135,
     angle_max_deg: 135, increment_deg: 0.25, max_range_m: 8, rate_hz: 15, noise_m: 0.01}
  - {name: tof_right, type: tof, width: 640, height: 480, fx: 525, fy: 525, cu: 319.5, cv: 239.5,
     xyz: [-0.35, -0.7, 2.2], look_at: [1.35, 0.21, 0.6], rate_hz: 15, noise_m: 0.005,
     dropout: 0.01, max_range_m: 6}
  - {name: tof_left, type: tof, width: 640, height: 480, fx: 525, fy: 525, cu: 319.5, cv: 239.5,
     xyz: [-0.35, 0.7, 2.2], look_at: [1.35, -0.21, 0.6], rate_hz: 15, noise_m: 0.005,
     dropout: 0.01, max_range_m: 6}
  - {name: tof_front, type: tof, width: 320, height: 240, fx: 262.5, fy: 262.5, cu: 159.5, cv: 119.5,
     xyz: [1.5, 1.0, 2.3], look_at: [0.5, -0.3, 1.0], rate_hz: 15, noise_m: 0.005,
     dropout: 0.01, max_range_m: 6}
people:
  - name: operator
    colour: [60, 90, 200]
    script:
      - {type: walk, waypoints: [[3.3, 0.3], [2.6, 0.0], [1.47, -0.25]], speed: 1.0, final_heading_deg: 180}
      - {type: reach, position: [1.47, -0.25], heading_deg: 180, period_s: 4.0, reach_s: 1.5,
         duration_s: 8}
      - {type: wander, zone: operator_side, speed: 0.8, seed: 3}
# The safety monitor's constants (scenarios/README.md); the rest are the defaults. ilot-sim renders
# the sensors between its joint samples, so on a loaded 2-core machine a joint state can be
# 50-80 ms old: its deadline is 150 ms here (a real controller's encoders: 3 control periods).
safety:
  joint_deadline_ms: 150
