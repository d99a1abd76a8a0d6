kind: scene
description: >
  A table with one extruded object, the fixed D-shaped prism, turned 30 deg: planar and
  curved sides and two convex corners for surface-, edge- and corner-features (seed 000).
table: {height: 0.10, size: [0.6, 0.8], xy: [0.6, 0.0], friction: 0.5}
objects:
  - model: d_shape
    on_table: {xy: [0.55, 0.05], yaw_deg: 30}
