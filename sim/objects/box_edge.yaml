kind: object
name: box_edge
description: >
  A fixed rigid box for edge tracking: its 0.30 m long top edges are the edges the
  discrete and continuous edge skills follow (seed 003, 4.2.1).
shape:
  type: box
  size: [0.12, 0.30, 0.15]   # x (depth), y (the long edges), z (height), metres
mass_kg: 0.0                 # fixed
friction: 0.5
color: [0.75, 0.75, 0.8, 1.0]
