# Baxter right arm (robots/baxter-right.yaml) in front of a table, with an operator on the far
# side of it (the thesis's simulated cell, THESIS-DIGEST.md §7). Base frame of the arm; the
# reference workspace grid spans x, y in [-1.01, 1.01] m and z in [-0.66, 0.86] m.
name: baxter-table
frame: base
objects:
  - {name: table,    type: box, center: [0.75, -0.20, -0.42], half: [0.25, 0.45, 0.02]}
  - {name: part_bin, type: box, center: [0.70, -0.35, -0.30], half: [0.10, 0.08, 0.10]}
  - {name: fixture,  type: cylinder, a: [0.60, 0.05, -0.40], b: [0.60, 0.05, -0.15], radius: 0.05}
  - {name: torso,    type: capsule, a: [0.98, 0.20, -0.60], b: [0.98, 0.20, 0.55], radius: 0.16, human: true}
  - {name: head,     type: sphere, center: [0.98, 0.20, 0.78], radius: 0.11, human: true}
  - {name: arm,      type: capsule, a: [0.95, 0.02, 0.40], b: [0.72, 0.00, -0.05], radius: 0.05, human: true}
