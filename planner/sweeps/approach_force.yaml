kind: sweep
description: >
  First contact on the tilted box edge (the default plan's start pose) with the approach
  skill alone: the force built up at the contact and the approach speed against the
  contact found and the largest force, over three seeds (noise of the sensors).
  18 short episodes (about 3-5 s of simulated time each).
skill:
  name: approach
  scene: box_edge_tilted
  params:
    start_pose: {xyz: [0.5176, 0.0452, 0.347], rpy_deg: [155.38, -30.85, 115.95]}
    direction: [0.1707, 0.6014, -0.7805]
    max_travel_m: 0.1
  limits: {max_sim_time_s: 20, force_limit_n: 20}
axes:
  seed: [0, 1, 2]
  params.approach.force_n: [1.0, 2.0, 4.0]
  params.approach.speed_m_s: [0.02, 0.04]
metrics: [status, success, n_contacts, n_ts, n_fts, max_force_n, sim_time_s]
plots:
  - {metric: max_force_n, axis: params.approach.force_n}
  - {metric: sim_time_s, axis: params.approach.speed_m_s}
