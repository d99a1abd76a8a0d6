kind: object
name: d_shape
description: >
  A "D": three planar sides and one half-cylinder (radius 50 mm), extruded 60 mm.
  Two convex corners between the planar sides; the arc joins its neighbours tangentially.
shape:
  type: profile
  height: 0.06
  start: [-0.03, -0.05]            # profile frame = object frame, metres
  path:
    - {type: line, to: [0.01, -0.05]}
    - {type: arc, to: [0.01, 0.05], angle_deg: 180}   # > 0: counter-clockwise (convex)
    - {type: line, to: [-0.03, 0.05]}
    - {type: line, to: [-0.03, -0.05]}                 # back to start: closed
mass_kg: 0.0
friction: 0.5
color: [0.85, 0.55, 0.25, 1.0]
