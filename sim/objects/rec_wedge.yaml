kind: object
name: rec_wedge
description: >
  Recognition set (seed 000), 1 of 9: a scalene triangle, three planar sides (130, 112,
  128 mm) and three sharp convex corners; extruded 60 mm.
shape:
  type: profile
  height: 0.06
  vertices: [[-0.06, -0.04], [0.07, -0.04], [-0.02, 0.06]]
mass_kg: 0.0
color: [0.80, 0.30, 0.30, 1.0]
