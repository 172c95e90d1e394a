# The thesis's use case (THESIS-DIGEST.md §0): a "cooking island" of a clutch-facing plant. Two
# formers make preforms, a press moulds them, a deburring station finishes them. A UR5e on a
# pedestal loads and unloads the press; one operator feeds the formers and the deburring
# station, a second one swaps the parts cart, which is pushed in and taken away on a schedule.
# Sensors: two 320x240 ToF cameras high on opposite sides, an RGB camera registered to the
# first one, a 2-D LiDAR at 25 cm beside the robot. Grid: 5 m x 5 m x 2.5 m at 5 cm.
name: cooking-island
seed: 42
robot:
  model: ../robots/ur5e.yaml
  base: {xyz: [0, 0, 0.80], rpy_deg: [0, 0, 0]}
  initial: {base: 180, shoulder: -90, elbow: 0, wrist1: -90, wrist2: 90}
  cycle: {stations: [press, above_press, former_out, above_out], move_s: 1.8, dwell_s: 0.6}
grid: {frame: base, origin: [-2.5, -2.5, -0.8], cell: 0.05, dims: [100, 100, 50]}
background:
  - {name: floor, type: box, center: [0, 0, -0.05], size: [10, 10, 0.1], colour: [105, 105, 105]}
  - {name: pedestal, type: cylinder, center: [0, 0, 0.4], radius: 0.15, height: 0.8, colour: [70, 70, 70]}
  # Press: base, bed, four columns, crown (the ram gap between bed and crown is open).
  - {name: press_base, type: box, center: [1.35, 0, 0.4], size: [0.9, 1.1, 0.8], colour: [30, 80, 160]}
  - {name: press_bed, type: box, center: [1.35, 0, 0.85], size: [0.7, 0.8, 0.1], colour: [150, 150, 160]}
  - {name: press_col_1, type: cylinder, center: [1.0, -0.45, 1.3], radius: 0.07, height: 1.0, colour: [150, 150, 160]}
  - {name: press_col_2, type: cylinder, center: [1.0, 0.45, 1.3], radius: 0.07, height: 1.0, colour: [150, 150, 160]}
  - {name: press_col_3, type: cylinder, center: [1.7, -0.45, 1.3], radius: 0.07, height: 1.0, colour: [150, 150, 160]}
  - {name: press_col_4, type: cylinder, center: [1.7, 0.45, 1.3], radius: 0.07, height: 1.0, colour: [150, 150, 160]}
  - {name: press_crown, type: box, center: [1.35, 0, 2.0], size: [0.9, 1.1, 0.4], colour: [30, 80, 160]}
  # Formers on the far side of the robot, each with an output table towards the robot.
  - {name: former_1, type: box, center: [-1.4, 1.1, 0.75], size: [0.8, 0.7, 1.5], colour: [40, 130, 70]}
  - {name: former_2, type: box, center: [-1.4, -1.1, 0.75], size: [0.8, 0.7, 1.5], colour: [40, 130, 70]}
  - {name: former_out_table, type: box, center: [-0.6, 0.0, 0.7], size: [0.5, 0.6, 0.05], colour: [160, 120, 80]}
  - {name: former_out_leg, type: cylinder, center: [-0.6, 0.0, 0.34], radius: 0.04, height: 0.68, colour: [90, 90, 90]}
  # Deburring station on the -y side.
  - {name: deburr_bench, type: box, center: [0.3, -1.6, 0.45], size: [1.0, 0.6, 0.9], colour: [120, 90, 60]}
  - {name: deburr_spindle, type: cylinder, center: [0.3, -1.75, 1.1], radius: 0.08, height: 0.4, colour: [180, 180, 180]}
  # Guard fence closing the robot-only side behind the press.
  - {name: fence, type: box, center: [1.35, 1.2, 1.0], size: [1.4, 0.04, 2.0], colour: [220, 200, 40]}
obstacles:
  - {name: preform_stack, type: cylinder, center: [-0.6, 0.15, 0.78], radius: 0.1, height: 0.1, colour: [200, 60, 40]}
movables:
  - name: parts_cart
    solids:
      - {type: box, center: [0, 0, 0.75], size: [0.8, 0.55, 0.04], colour: [60, 140, 200]}
      - {type: box, center: [0, 0, 0.12], size: [0.8, 0.55, 0.04], colour: [60, 140, 200]}   # below the LiDAR plane
      - {type: cylinder, center: [0.36, 0.24, 0.4], radius: 0.02, height: 0.8, colour: [80, 80, 80]}
      - {type: cylinder, center: [-0.36, 0.24, 0.4], radius: 0.02, height: 0.8, colour: [80, 80, 80]}
      - {type: cylinder, center: [0.36, -0.24, 0.4], radius: 0.02, height: 0.8, colour: [80, 80, 80]}
      - {type: cylinder, center: [-0.36, -0.24, 0.4], radius: 0.02, height: 0.8, colour: [80, 80, 80]}
      - {type: box, center: [0, 0, 0.85], size: [0.5, 0.4, 0.16], colour: [200, 160, 40]}
    schedule:
      - {t_s: 0, xy: [-2.3, -0.2], yaw_deg: 90}
      - {t_s: 3, xy: [-1.6, -0.2], yaw_deg: 90}       # pushed in
      - {t_s: 8, xy: [-1.6, -0.2], yaw_deg: 90}       # parked for loading
      - {t_s: 11, xy: [-2.3, 1.9], yaw_deg: 0}        # taken away
      - {t_s: 12, xy: [-2.3, 1.9], present: false}    # out of the cell
      - {t_s: 20, xy: [-2.3, -0.2], yaw_deg: 90}      # a fresh cart
      - {t_s: 23, xy: [-1.6, -0.2], yaw_deg: 90}
zones:
  - {name: robot_only, kind: robot_only, polygon: [[0.35, -0.9], [2.0, -0.9], [2.0, 1.2], [0.35, 1.2]]}
  - {name: collaborative, kind: collaborative, polygon: [[-1.0, -1.2], [0.35, -1.2], [0.35, 1.2], [-1.0, 1.2]]}
  - {name: operator_aisle, kind: human_only, polygon: [[-2.4, -0.7], [-1.0, -0.7], [-1.0, 0.7], [-2.4, 0.7]]}
  - {name: deburr_area, kind: human_only, polygon: [[-0.5, -2.4], [1.2, -2.4], [1.2, -1.9], [-0.5, -1.9]]}
stations:
  - {name: press, joints: {base: 180, shoulder: -20, elbow: -50, wrist1: -20, wrist2: 90}}
  - {name: above_press, joints: {base: 180, shoulder: -60, elbow: -30, wrist1: -90, wrist2: 90}}
  - {name: former_out, joints: {base: 0, shoulder: -20, elbow: -60, wrist1: -10, wrist2: 90}}
  - {name: above_out, joints: {base: 0, shoulder: -60, elbow: -30, wrist1: -90, wrist2: 90}}
  # Picks and places next to the former output table (issue 14): the tool point 1 cm above the
  # table top at the station, reached along a straight 10 cm line down (the pre-grasp is 10 cm
  # above), exact-checked at collaborative speed, and the same line back up for the retreat.
  - {name: out_pick, kind: pick, joints: {base: 347.16, shoulder: 23.27, elbow: -83.53, wrist1: -10, wrist2: 90},
     approach: {direction: [0, 0, -1], distance_m: 0.10}}
  - {name: out_place, kind: place, joints: {base: 329.17, shoulder: 23.15, elbow: -46.75, wrist1: -10, wrist2: 90},
     approach: {direction: [0, 0, -1], distance_m: 0.10}}
sensors:
  - {name: tof_east, type: tof, width: 320, height: 240, fx: 260, fy: 260, xyz: [2.3, -2.3, 2.6],
     look_at: [0, 0, 0.6], rate_hz: 30, noise_m: 0.008, dropout: 0.01, max_range_m: 7}
  - {name: rgb_east, type: rgb, registered_to: tof_east, rate_hz: 30}
  # Both ToF cameras are triggered together: with offset phases the grid (which fuses one
  # camera per update) flickers between free and unknown where only one camera sees a cell.
  - {name: tof_west, type: tof, width: 320, height: 240, fx: 260, fy: 260, xyz: [-2.3, 2.3, 2.6],
     look_at: [0, 0, 0.6], rate_hz: 30, noise_m: 0.008, dropout: 0.01, max_range_m: 7}
  - {name: lidar, type: lidar, xy: [-0.3, -0.35], height: 0.25, yaw_deg: 180, angle_min_deg: -135,
     angle_max_deg: 135, increment_deg: 0.5, max_range_m: 8, rate_hz: 30, noise_m: 0.01}
people:
  - name: former_operator
    colour: [60, 90, 200]
    script:
      - {type: walk, waypoints: [[-1.9, 0.5], [-0.95, 0.55]], speed: 1.1, final_heading_deg: 0}
      - {type: reach, position: [-0.95, 0.55], heading_deg: -20, period_s: 4, reach_s: 1.5,
         reach_max: 0.7, duration_s: 4}
      - {type: walk, waypoints: [[-0.95, 0.55], [-0.75, -1.1], [-0.6, -2.1], [0.2, -2.1]], speed: 1.0,
         final_heading_deg: 90}
      - {type: reach, position: [0.2, -2.1], heading_deg: 90, period_s: 3, reach_s: 1.5,
         duration_s: 6}
      - {type: wander, zone: operator_aisle, speed: 0.8, seed: 1}
  - name: cart_operator
    colour: [200, 90, 60]
    body: {scale: 1.05}
    script:
      - {type: walk, waypoints: [[-2.85, -0.2], [-2.15, -0.2]], speed: 0.233, final_heading_deg: 0,
         duration_s: 8}   # pushes the cart in, stays while it is loaded
      - {type: wander, zone: operator_aisle, speed: 0.9, seed: 2}
# The safety monitor's constants (scenarios/README.md); the rest are the defaults. ilot-sim renders
# the sensors between its joint samples, so on a loaded 2-core machine a joint state can be
# 50-80 ms old: its deadline is 150 ms here (a real controller's encoders: 3 control periods).
safety:
  joint_deadline_ms: 150
