kind: object
name: rec_tombstone
description: >
  Recognition set (seed 000), 5 of 9: a quadrilateral with one corner rounded by a 30 mm
  fillet (curved side) and three sharp corners; extruded 60 mm.
shape:
  type: profile
  height: 0.06
  vertices: [[-0.05, -0.05], [0.06, -0.05], [0.06, 0.05], [-0.04, 0.04]]
  fillet: [0.0, 0.0, 0.03, 0.0]
mass_kg: 0.0
color: [0.60, 0.60, 0.60, 1.0]
