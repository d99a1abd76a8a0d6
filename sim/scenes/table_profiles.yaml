kind: scene
description: >
  Several uniform cross-section objects on a table, for recognition (seed 000): the D shape
  and the rounded trapezoid (fixed), the saddle block (free, 0.4 kg) and an inline puck.
table: {height: 0.10, size: [0.6, 0.8], xy: [0.6, 0.0]}
objects:
  - model: d_shape
    on_table: {xy: [0.50, 0.20], yaw_deg: 30}
  - model: rounded_trapezoid
    on_table: {xy: [0.65, 0.00], yaw_deg: -15}
  - model: saddle_block
    on_table: {xy: [0.50, -0.20], yaw_deg: 90}
  - name: puck
    shape: {type: cylinder, radius: 0.03, height: 0.02}
    mass_kg: 0.05
    color: [0.2, 0.2, 0.2, 1.0]
    on_table: {xy: [0.75, 0.25]}
