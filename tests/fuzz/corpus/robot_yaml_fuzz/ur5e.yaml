# Universal Robots UR5e, 3-D C-space of the first three axes (base, shoulder, elbow) at 10
# degrees, all three as full turns; the wrist (axes 4-6) and any tool are enclosed by an
# envelope sphere about the wrist-1 centre. DH: UR's published standard DH table; link
# capsules approximate the published link diameters.
name: ur5e
base: {xyz: [0, 0, 0], rpy_deg: [0, 0, 0]}
joints:
  - {name: base,     type: revolute, d: 0.1625, alpha_deg: 90, min_deg: -360, max_deg: 360}
  - {name: shoulder, type: revolute, r: -0.425, min_deg: -360, max_deg: 360}
  - {name: elbow,    type: revolute, r: -0.3922, min_deg: -180, max_deg: 180}
  - {name: wrist1,   type: revolute, d: 0.1333, alpha_deg: 90, min_deg: -360, max_deg: 360}
  - {name: wrist2,   type: revolute, d: 0.0997, alpha_deg: -90, min_deg: -360, max_deg: 360}
  - {name: wrist3,   type: revolute, d: 0.0996, min_deg: -360, max_deg: 360}
cspace:
  joints: [base, shoulder, elbow]
  step: [10, 10, 10]
  periodic: [base, shoulder, elbow]
wrist:
  mode: envelope
  center: {frame: 3, xyz: [0, 0, 0.1333]}
reference_grid: {origin: [-0.9, -0.9, -0.7], cell: 0.025, dims: [72, 72, 68]}
bodies:
  - name: base_link
    frame: 0
    shapes: [{type: cylinder, a: [0, 0, 0], b: [0, 0, 0.1625], radius: 0.075}]
  - name: shoulder_link         # housing along the shoulder axis (z1)
    frame: 1
    shapes: [{type: capsule, a: [0, 0, -0.06], b: [0, 0, 0.138], radius: 0.075}]
  - name: upper_arm
    frame: 2
    shapes:
      - {type: capsule, a: [0.425, 0, 0.138], b: [0, 0, 0.138], radius: 0.06}
      - {type: capsule, a: [0, 0, 0.0], b: [0, 0, 0.138], radius: 0.06}
  - name: forearm
    frame: 3
    shapes: [{type: capsule, a: [0.3922, 0, 0.01], b: [0, 0, 0.01], radius: 0.05}]
  - name: wrist_envelope
    frame: 3
    envelope: true
    shapes: [{type: sphere, center: [0, 0, 0.1333], radius: 0.21}]
  - name: wrist1_link
    frame: 4
    shapes: [{type: capsule, a: [0, 0, 0], b: [0, 0, 0.0997], radius: 0.045}]
  - name: wrist2_link
    frame: 5
    shapes: [{type: capsule, a: [0, 0, 0], b: [0, 0, 0.0996], radius: 0.045}]
  - name: flange
    frame: 6
    shapes: [{type: capsule, a: [0, 0, -0.02], b: [0, 0, 0], radius: 0.04}]
# Safety monitor (common/risk): control points (shoulder 0.15 m, wrist and effector 0.08 m) and
# the protective-stop data (UR5e, stop category 1, about 2.5 m/s^2 at the tool).
safety:
  control_points:
    - {name: shoulder, frame: 1, xyz: [0, 0, 0], radius: 0.15}
    - {name: wrist, frame: 4, xyz: [0, 0, 0], radius: 0.08}
    - {name: effector, frame: 6, xyz: [0, 0, 0], radius: 0.08}
  stopping: {deceleration_mps2: 2.5}
  moving_mass_kg: 20
