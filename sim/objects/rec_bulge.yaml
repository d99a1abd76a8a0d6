kind: object
name: rec_bulge
description: >
  Recognition set (seed 000), 6 of 9: a trapezoid whose long side bulges outwards as a
  shallow arc (radius ~ 90 mm, curvature class 0: it reads as flat to the pad);
  extruded 60 mm.
shape:
  type: profile
  height: 0.06
  start: [-0.06, -0.04]
  path:
    - {type: arc, to: [0.06, -0.04], radius: 0.09}
    - {type: line, to: [0.03, 0.05]}
    - {type: line, to: [-0.04, 0.05]}
    - {type: line, to: [-0.06, -0.04]}
mass_kg: 0.0
color: [0.70, 0.40, 0.70, 1.0]
