kind: object
name: rec_d
description: >
  Recognition set (seed 000), 4 of 9: a lopsided "D": a half-cylinder of radius 40 mm
  joined tangentially to two planar sides of different lengths, closed by a slanted
  back; extruded 60 mm.
shape:
  type: profile
  height: 0.06
  start: [-0.06, -0.04]
  path:
    - {type: line, to: [0.01, -0.04]}
    - {type: arc, to: [0.01, 0.04], angle_deg: 180}
    - {type: line, to: [-0.03, 0.04]}
    - {type: line, to: [-0.06, -0.04]}
mass_kg: 0.0
color: [0.85, 0.55, 0.25, 1.0]
