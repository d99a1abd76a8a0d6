kind: object
name: rec_rounded
description: >
  Recognition set (seed 000), 8 of 9: a pentagon with fillets of three sizes (8, 15 and
  25 mm: curvature classes 4, 2-3 and 1) and two sharp corners; extruded 60 mm.
shape:
  type: profile
  height: 0.06
  vertices: [[-0.06, -0.05], [0.06, -0.05], [0.07, 0.02], [0.0, 0.06], [-0.06, 0.03]]
  fillet: [0.008, 0.015, 0.0, 0.025, 0.0]
mass_kg: 0.0
color: [0.90, 0.80, 0.30, 1.0]
