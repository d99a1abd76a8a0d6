kind: plan
name: default
description: >
  Discrete edge exploration (sec. 4.2) of the tilted box edge: approach the object from
  above, then track the edge point by point with both sensors in both directions. The
  run succeeds when at least two contacts on the edge were collected.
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
            params: {direction: [0, 0, -1], max_travel_m: 0.15, force_n: 2.0}
      - skill: discrete_edge_track
        params: {sensors: combined, step_m: 0.01, force_n: 8.0, both_directions: true}
      - condition: "n_contacts >= 2"
        name: edge found?
