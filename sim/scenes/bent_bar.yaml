kind: scene
description: >
  Bent bar exploration (seed 001, 4.3.6): a fixed flat bar bent by 45 deg (radius 0.25 m)
  in the plane of its top edge, top edge at z = 0.315 m; it starts at (0.5, 0.2) heading -y
  and curves toward +x, ending near (0.65, -0.15).
table: {height: 0.10, size: [0.6, 0.8], xy: [0.6, 0.0]}
objects:
  - model: bent_bar_one_plane
    pose: {xyz: [0.50, 0.20, 0.30], rpy_deg: [0, 0, -90]}
