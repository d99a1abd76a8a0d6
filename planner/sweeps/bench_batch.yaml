kind: sweep
description: >
  The sweep 'explore bench batch' times: six first contacts on the tilted box edge with the
  approach skill (the default plan's start pose), one per seed; each episode is about 4 s
  of simulated time, several seconds of wall time, so process start-up does not dominate.
skill:
  name: approach
  scene: box_edge_tilted
  params:
    start_pose: {xyz: [0.5176, 0.0452, 0.347], rpy_deg: [155.38, -30.85, 115.95]}
    direction: [0.1707, 0.6014, -0.7805]
    max_travel_m: 0.1
    force_n: 2.0
  limits: {max_sim_time_s: 20, force_limit_n: 20}
axes:
  seed: [0, 1, 2, 3, 4, 5]
metrics: [status, n_contacts, n_ts, n_fts, max_force_n, sim_time_s]
plots:
  - {metric: max_force_n, axis: seed}
