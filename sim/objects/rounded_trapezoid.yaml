kind: object
name: rounded_trapezoid
description: >
  An isosceles trapezoid with all four corners filleted (radius 12 mm), extruded 50 mm:
  four planar sides joined tangentially by four curved ones (no sharp corner).
shape:
  type: profile
  height: 0.05
  vertices: [[-0.06, -0.04], [0.06, -0.04], [0.035, 0.04], [-0.035, 0.04]]
  fillet: 0.012
mass_kg: 0.0
friction: 0.5
color: [0.3, 0.6, 0.85, 1.0]
