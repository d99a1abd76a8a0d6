kind: scene
description: >
  A bar bent upwards and sideways (seed 001, 4.3.7): starts at (0.45, 0.24, 0.25) heading -y,
  rises 0.1 m and curves toward +x.
table: {height: 0.10, size: [0.6, 0.8], xy: [0.6, 0.0]}
objects:
  - model: bent_bar_two_planes
    pose: {xyz: [0.45, 0.24, 0.25], rpy_deg: [0, 0, -90]}
