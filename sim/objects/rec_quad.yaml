kind: object
name: rec_quad
description: >
  Recognition set (seed 000), 2 of 9: an irregular quadrilateral, four planar sides and
  four sharp convex corners of different angles; extruded 60 mm.
shape:
  type: profile
  height: 0.06
  vertices: [[-0.05, -0.05], [0.06, -0.04], [0.04, 0.05], [-0.06, 0.03]]
mass_kg: 0.0
color: [0.30, 0.70, 0.30, 1.0]
