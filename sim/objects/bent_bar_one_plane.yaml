kind: object
name: bent_bar_one_plane
description: >
  A flat metal bar bent in one plane, the plane of its top edge (seed 001, 4.3.6: the
  edge orientation about z changes along the bar; the reconstruction fits its radius).
shape:
  type: bar
  section: [0.006, 0.03]
  path:
    - {type: straight, length: 0.10}
    - {type: bend, radius: 0.25, angle_deg: 45, plane: xy}   # turns toward local +y
    - {type: straight, length: 0.10}
mass_kg: 0.0
friction: 0.4
color: [0.6, 0.62, 0.66, 1.0]
