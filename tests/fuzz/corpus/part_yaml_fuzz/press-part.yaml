# A grasped preform (the press's part) held under the suction cup: 20 x 15 x 4 cm.
name: press-part
shapes:
  - {type: box, center: [0, 0, 0.16], half: [0.10, 0.075, 0.02]}
