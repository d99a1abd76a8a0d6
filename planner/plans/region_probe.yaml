kind: plan
name: region_probe
description: >
  Probe a few points across the top of the box in the default scene (top face at
  z = 0.25 m, front edge along y at x = 0.49 m) and classify the region they cover.
robot: iiwa
scene: default
seed: 0
limits: {max_sim_time_s: 200, force_limit_n: 20}
tree:
  sequence:
    memory: true
    children:
      - skill: probe_region
        params:
          points:
            - [0.55, -0.05, 0.30]
            - [0.55, 0.00, 0.30]
            - [0.55, 0.05, 0.30]
            - [0.51, 0.00, 0.30]
          approach: [0, 0, -1]
          max_travel_m: 0.1
          cavity_travel_m: 0.02
      - condition: "n_contacts >= 1"
        name: touched something?
