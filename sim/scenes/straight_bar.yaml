kind: scene
description: >
  Straight bar following (seed 001, 4.3.4): a fixed flat bar on its narrow side, 0.4 m long,
  its top edge at z = 0.315 m, running from (0.55, 0.2) to (0.55, -0.2) above a table.
table: {height: 0.10, size: [0.6, 0.8], xy: [0.6, 0.0]}
objects:
  - model: straight_bar
    pose: {xyz: [0.55, 0.20, 0.30], rpy_deg: [0, 0, -90]}
