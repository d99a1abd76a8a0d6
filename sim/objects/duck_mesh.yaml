kind: object
name: duck_mesh
description: >
  PyBullet's rubber duck as a mesh object: collision from the file's convex
  decomposition (one convex hull per object in the OBJ). A free body of 0.1 kg.
shape:
  type: mesh
  file: pybullet_data:duck_vhacd.obj   # or a path relative to this file
  scale: 0.05
mass_kg: 0.1
friction: 0.6
color: [0.95, 0.85, 0.2, 1.0]
