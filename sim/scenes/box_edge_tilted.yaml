kind: scene
description: >
  An edge of a box at an arbitrary pose in space: the fixed box_edge box rolled 20 deg,
  pitched 10 deg and turned 30 deg. Its highest long edge runs obliquely from about
  (0.585, -0.072, 0.279) to (0.459, 0.181, 0.380): 0.62-0.65 m from the iiwa base at the
  origin, rising 0.1 m along its 0.3 m. No table.
objects:
  - model: box_edge
    pose: {xyz: [0.55, 0.10, 0.25], rpy_deg: [20, 10, 30]}
