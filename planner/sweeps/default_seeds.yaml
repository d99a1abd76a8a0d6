kind: sweep
description: >
  The default plan (discrete edge tracking of the tilted box edge, sec. 4.2) over five
  seeds, two step lengths and the two tactile presets: how many contacts and edge segments
  it collects, and the largest force. 20 full runs (about 30 s of simulated time each).
plan: default
axes:
  seed: [0, 1, 2, 3, 4]
  params.discrete_edge_track.step_m: [0.01, 0.02]
  sensors.tactile: [wts0614, array16x16]
metrics: [status, success, n_contacts, n_ts, n_fts, n_edges, max_force_n, sim_time_s]
plots:
  - {metric: n_contacts, axis: params.discrete_edge_track.step_m}
  - {metric: n_contacts, axis: sensors.tactile}
