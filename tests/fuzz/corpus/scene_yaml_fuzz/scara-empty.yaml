# No obstacles: the SCARA's C-space is free (D = +inf everywhere); planners go straight.
name: scara-empty
frame: base
objects: []
