kind: plan
name: region_probe
description: >
  Probe a few points of a region's plane laid on the top face of the box in the default
  scene (top face at z = 0.25 m, x 0.49-0.61 m, y -0.15-0.15 m) and classify them (seed 002):
  the three points over the box are surface, the one beside it (y = 0.21 m, the table lies
  0.15 m below the plane, deeper than max_travel_m) is a hole.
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
            - [0.55, -0.05, 0.25]
            - [0.55, 0.00, 0.25]
            - [0.51, 0.05, 0.25]
            - [0.55, 0.21, 0.25]
          approach: [0, 0, -1]
          max_travel_m: 0.1
          cavity_travel_m: 0.02
      - condition: "n_contacts >= 1"
        name: touched something?
