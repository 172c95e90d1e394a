# Baxter (Rethink Robotics) right arm. DH from the thesis (THESIS-DIGEST.md §3) with Rethink's
# exact lengths; joint limits and collision cylinder radius (0.06 m) from baxter_description's
# URDF. Planning C-space: S0, S1, E0, E1 at 10 degrees (20 x 19 x 36 x 16 = 218,880 C-cells,
# E0 treated as a full turn as the thesis does). The wrist (W0..W2) and any tool are enclosed by
# an envelope sphere about the wrist centre.
name: baxter-right
base: {xyz: [0, 0, 0], rpy_deg: [0, 0, 0]}
joints:
  - {name: S0, type: revolute, d: 0.2703, r: 0.069, alpha_deg: -90, min_deg: -97.494, max_deg: 97.494}
  - {name: S1, type: revolute, d: 0.0, r: 0.0, alpha_deg: 90, min_deg: -123.0, max_deg: 60.0}
  - {name: E0, type: revolute, d: 0.3644, r: 0.069, alpha_deg: -90, min_deg: -174.987, max_deg: 174.987}
  - {name: E1, type: revolute, d: 0.0, r: 0.0, alpha_deg: 90, min_deg: -2.864, max_deg: 150.0}
  - {name: W0, type: revolute, d: 0.3743, r: 0.01, alpha_deg: -90, min_deg: -175.25, max_deg: 175.25}
  - {name: W1, type: revolute, d: 0.0, r: 0.0, alpha_deg: 90, min_deg: -90.0, max_deg: 120.0}
  - {name: W2, type: revolute, d: 0.2295, r: 0.0, alpha_deg: 0, min_deg: -175.25, max_deg: 175.25}
cspace:
  joints: [S0, S1, E0, E1]
  step: [10, 10, 10, 10]        # degrees
  periodic: [E0]
wrist:
  mode: envelope
  center: {frame: 4, xyz: [0, 0, 0.3743]}
reference_grid: {origin: [-1.0125, -1.0125, -0.6625], cell: 0.025, dims: [81, 81, 61]}
bodies:
  - name: upper_shoulder        # S0 column, fixed to the base (labelled robot by perception)
    frame: 0
    shapes: [{type: cylinder, a: [0, 0, 0], b: [0, 0, 0.2722], radius: 0.06}]
  - name: lower_shoulder        # S1 housing and the offset from the S0 axis
    frame: 1
    shapes:
      - {type: capsule, a: [0, 0, -0.06], b: [0, 0, 0.06], radius: 0.06}
      - {type: capsule, a: [-0.069, 0, 0], b: [0, 0, 0], radius: 0.06}
  - name: upper_elbow           # upper arm along z2
    frame: 2
    shapes: [{type: capsule, a: [0, 0, 0], b: [0, 0, 0.3644], radius: 0.06}]
  - name: lower_elbow           # E1 housing and the elbow offset
    frame: 3
    shapes:
      - {type: capsule, a: [0, 0, -0.05], b: [0, 0, 0.05], radius: 0.06}
      - {type: capsule, a: [-0.069, 0, 0], b: [0, 0, 0], radius: 0.06}
  - name: forearm
    frame: 4
    shapes: [{type: capsule, a: [0, 0, 0], b: [0, 0, 0.3743], radius: 0.06}]
  - name: wrist_envelope        # encloses W0..W2 and the hand for every wrist pose
    frame: 4
    envelope: true
    shapes: [{type: sphere, center: [0, 0, 0.3743], radius: 0.30}]
  - name: lower_forearm         # W1 housing
    frame: 5
    shapes: [{type: capsule, a: [0, 0, -0.05], b: [0, 0, 0.05], radius: 0.06}]
  - name: wrist_hand
    frame: 6
    shapes: [{type: capsule, a: [0, 0, 0], b: [0, 0, 0.2295], radius: 0.05}]
# Safety monitor (common/risk): control points of THESIS-DIGEST.md §7 (shoulder 0.15 m, wrist and
# effector 0.08 m) and the protective-stop data of the arm.
safety:
  control_points:
    - {name: shoulder, frame: 2, xyz: [0, 0, 0], radius: 0.15}
    - {name: wrist, frame: 4, xyz: [0, 0, 0.3743], radius: 0.08}
    - {name: effector, frame: 7, xyz: [0, 0, 0], radius: 0.08}
  stopping: {deceleration_mps2: 2.5}
  moving_mass_kg: 12
