kind: object
name: bow_wedge
description: >
  Bag-of-words dataset object (sim/bow_objects.py): a ramp rising 1 to 8 mm over 90 mm: a slanted plane. A 2 mm slab with
  a relief up to ~8 mm, pressed from above by the pad (explore dataset collect).
shape:
  type: mesh
  file: bow_meshes/bow_wedge.obj
  scale: 0.001                 # the mesh is in millimetres
  concave: true                # exact triangles (fixed body): exact tactile rays
mass_kg: 0.0
friction: 0.5
color: [0.6, 0.6, 0.65, 1.0]
