kind: plan
name: default
description: >
  Discrete edge exploration (sec. 4.2) of the tilted box edge: start 2 cm off the middle of
  the box's highest long edge with the pad misaligned by 10 deg (as in the paper's TS/FTS
  comparison), approach along the pad normal, then track the edge point by point with both
  sensors in both directions. The run succeeds when at least two contacts were collected.
robot: iiwa
scene: box_edge_tilted
seed: 0
limits: {max_sim_time_s: 300, force_limit_n: 20}
tree:
  sequence:
    name: explore edge
    memory: true
    children:
      - retry:
          attempts: 2
          child:
            skill: approach
            params:
              # 2 cm off the edge's middle: long side along it, pitched 10 deg, turned 5 deg
              start_pose: {xyz: [0.5176, 0.0452, 0.347], rpy_deg: [155.38, -30.85, 115.95]}
              direction: [0.1707, 0.6014, -0.7805]   # the pad normal at the start pose
              max_travel_m: 0.1
              force_n: 2.0
      - skill: discrete_edge_track
        params: {sensors: combined, step_m: 0.02, force_n: 8.0, both_directions: true}
      - condition: "n_contacts >= 2"
        name: edge found?
