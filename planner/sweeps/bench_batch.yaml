kind: sweep
description: >
  The sweep 'explore bench batch' times: the default plan (discrete edge tracking of the
  tilted box edge) over six seeds; each episode is a full run of about 30 s of simulated
  time and ten or more seconds of wall time, so process start-up (imports, compiled-kernel
  cache loads) does not dominate the comparison.
plan: default
axes:
  seed: [0, 1, 2, 3, 4, 5]
metrics: [status, n_contacts, n_ts, n_fts, max_force_n, sim_time_s]
plots:
  - {metric: n_contacts, axis: seed}
