# A suction gripper: a 12 cm tube and a 4 cm cup on the flange (flange frame, z out of the flange).
name: suction-gripper
shapes:
  - {type: capsule, a: [0, 0, 0], b: [0, 0, 0.12], radius: 0.025}
  - {type: cylinder, a: [0, 0, 0.12], b: [0, 0, 0.14], radius: 0.02}
