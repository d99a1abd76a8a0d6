kind: object
name: bent_bar_two_planes
description: >
  A flat metal bar bent upwards (plane xz) and curved in the plane of its top edge
  (plane xy), as in seed 001, 4.3.7 (exploration of a bar bent in two planes).
shape:
  type: bar
  section: [0.006, 0.03]
  path:
    - {type: straight, length: 0.08}
    - {type: bend, radius: 0.30, angle_deg: 20, plane: xz}   # rises
    - {type: bend, radius: 0.25, angle_deg: 40, plane: xy}   # curves sideways
    - {type: bend, radius: 0.30, angle_deg: -20, plane: xz}  # levels out again
    - {type: straight, length: 0.08}
mass_kg: 0.0
friction: 0.4
color: [0.6, 0.62, 0.66, 1.0]
