kind: object
name: rec_sector
description: >
  Recognition set (seed 000), 9 of 9: a quarter-disc sector of radius 100 mm (two planar
  sides meeting at a right angle, one curved side of curvature class 0-1) with the apex
  cut off by a short chamfer; extruded 60 mm.
shape:
  type: profile
  height: 0.06
  start: [-0.03, -0.05]
  path:
    - {type: line, to: [0.05, -0.05]}
    - {type: arc, to: [-0.05, 0.05], centre: [-0.05, -0.05]}
    - {type: line, to: [-0.05, -0.03]}
    - {type: line, to: [-0.03, -0.05]}
mass_kg: 0.0
color: [0.45, 0.35, 0.25, 1.0]
