kind: object
name: rec_pentagon
description: >
  Recognition set (seed 000), 3 of 9: an irregular pentagon, five planar sides (one too
  short for a flush touch) and five convex corners; extruded 60 mm.
shape:
  type: profile
  height: 0.06
  vertices: [[-0.05, -0.05], [0.05, -0.05], [0.07, 0.01], [0.0, 0.06], [-0.06, 0.02]]
mass_kg: 0.0
color: [0.30, 0.30, 0.80, 1.0]
