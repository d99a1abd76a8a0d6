kind: plan
name: default
description: >
  Discrete edge exploration (sec. 4.2) of the tilted box edge from a coarse prior, as a user
  knows it: the object is somewhere in a 0.9 x 0.9 x 0.75 m box of the world. From the home
  pose, find_edge touches the box's face, levels the pad on it, palpates across it to its
  edge and puts the pad across that edge, pitched 10 deg (below the critical angle); the
  edge is then tracked point by point with both sensors in both directions. The run
  succeeds when the tracking skill fitted an edge through its own edge contacts (it checks
  that they are edge imprints on one line; face contacts are no edge evidence).
robot: iiwa
scene: box_edge_tilted
seed: 0
limits: {max_sim_time_s: 300, force_limit_n: 20}
tree:
  sequence:
    name: explore edge
    memory: true
    children:
      - skill: find_edge
        params:
          # a coarse prior: about 3x the box's extent, its centre a few cm off the box's
          region_center: [0.57, 0.08, 0.27]
          region_size: [0.9, 0.9, 0.75]
          tilt_deg: 10.0
      - skill: discrete_edge_track
        params: {sensors: combined, step_m: 0.02, force_n: 8.0, both_directions: true}
      - condition: "n_edges >= 1"
        name: edge found?
