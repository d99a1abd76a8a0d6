kind: scene
description: >
  Model-based tactile recognition (seed 000): one object of the rec_* set (the
  tombstone) on the table, turned so its long planar side faces the robot (the face lies
  in the plane x = 0.60 m, y from -0.06 to 0.05 m, z from 0.10 to 0.16 m): recognition in
  the table plane needs sideways touches, which the iiwa reaches only at its workspace edge
  here (the shipped plan identify_object uses rec_lying instead).
table: {height: 0.10, size: [0.6, 0.8], xy: [0.6, 0.0], friction: 0.5}
objects:
  - model: rec_tombstone
    on_table: {xy: [0.65, 0.0], yaw_deg: -90}
robot_base: {xyz: [0.0, 0.0, 0.0], rpy_deg: [0.0, 0.0, 0.0]}
