kind: object
name: rec_notch
description: >
  Recognition set (seed 000), 7 of 9: a block with a concave circular bite (radius 25 mm)
  out of one side: the concave side gives no feature to a flat pad, its two rims are
  convex corners; extruded 60 mm.
shape:
  type: profile
  height: 0.06
  start: [-0.06, -0.045]
  path:
    - {type: line, to: [0.06, -0.045]}
    - {type: line, to: [0.06, 0.045]}
    - {type: line, to: [0.02, 0.045]}
    - {type: arc, to: [-0.025, 0.045], radius: -0.025}
    - {type: line, to: [-0.06, 0.045]}
    - {type: line, to: [-0.06, -0.045]}
mass_kg: 0.0
color: [0.25, 0.65, 0.70, 1.0]
