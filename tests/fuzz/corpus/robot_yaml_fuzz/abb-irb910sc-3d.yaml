# ABB IRB 910SC-3/0.55 SCARA, 3-D C-space (q1, q2 and the prismatic quill q3).
# DH from THESIS-DIGEST.md §3; frame 0 is at the height of link 1. Only the tool flange (q4)
# is enveloped: a rotation about the quill axis.
name: abb-irb910sc-3d
base: {xyz: [0, 0, 0], rpy_deg: [0, 0, 0]}
joints:
  - {name: q1, type: revolute, r: 0.30, min_deg: -140, max_deg: 140}
  - {name: q2, type: revolute, r: 0.25, min_deg: -150, max_deg: 150}
  - {name: q3, type: prismatic, min: -0.18, max: 0.0}
  - {name: q4, type: revolute, min_deg: -400, max_deg: 400}
cspace:
  joints: [q1, q2, q3]
  step: [5, 5, 0.02]          # degrees, degrees, metres
wrist:
  mode: envelope
  center: {frame: 3, xyz: [0, 0, 0]}
reference_grid: {origin: [-0.6, -0.6, -0.4], cell: 0.025, dims: [48, 48, 24]}
bodies:
  - name: base_column
    frame: 0
    shapes: [{type: cylinder, a: [0, 0, -0.20], b: [0, 0, 0.05], radius: 0.09}]
  - name: link1                 # rectangle from axis 1 to axis 2
    frame: 1
    shapes: [{type: box, center: [-0.15, 0, 0], half: [0.20, 0.07, 0.05]}]
  - name: link2
    frame: 2
    shapes: [{type: box, center: [-0.125, 0, 0.09], half: [0.17, 0.06, 0.04]}]
  - name: quill
    frame: 3
    shapes: [{type: cylinder, a: [0, 0, -0.02], b: [0, 0, 0.15], radius: 0.02}]
# Safety monitor (common/risk): control points (elbow as the shoulder point 0.15 m, the quill top
# as the wrist, the tool at the quill's end 0.08 m) and the protective-stop data.
safety:
  control_points:
    - {name: shoulder, frame: 1, xyz: [0, 0, 0], radius: 0.15}
    - {name: wrist, frame: 2, xyz: [0, 0, 0], radius: 0.08}
    - {name: effector, frame: 3, xyz: [0, 0, 0], radius: 0.08}
  stopping: {deceleration_mps2: 3.0}
  moving_mass_kg: 8
