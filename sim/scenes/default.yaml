kind: scene
description: >
  The default exploration scene: a KUKA iiwa at the world origin (pointing up) and a
  table with a fixed box whose top edges can be tracked. The box's front top edge runs
  along y at x = 0.49 m, z = 0.25 m.
table:
  height: 0.10          # z of the table top, metres
  size: [0.6, 0.8]      # x, y
  xy: [0.6, 0.0]        # centre of the table in world
  friction: 0.5
objects:
  - model: box_edge
    on_table: {xy: [0.55, 0.0], yaw_deg: 0}
robot_base: {xyz: [0.0, 0.0, 0.0], rpy_deg: [0.0, 0.0, 0.0]}
