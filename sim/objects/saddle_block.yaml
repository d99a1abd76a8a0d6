kind: object
name: saddle_block
description: >
  A block with a concave circular scoop in one long side (120 degree arc): planar sides,
  a concave curved side and six convex corners (the scoop's rims are sharp 120 degree
  lips). Free (0.4 kg) so it can be pushed.
shape:
  type: profile
  height: 0.05
  start: [-0.05, -0.03]
  path:
    - {type: line, to: [0.05, -0.03]}
    - {type: line, to: [0.05, 0.03]}
    - {type: line, to: [0.03, 0.03]}
    - {type: arc, to: [-0.03, 0.03], angle_deg: -120}  # < 0: clockwise (concave)
    - {type: line, to: [-0.05, 0.03]}
    - {type: line, to: [-0.05, -0.03]}
mass_kg: 0.4
friction: 0.5
color: [0.4, 0.75, 0.4, 1.0]
