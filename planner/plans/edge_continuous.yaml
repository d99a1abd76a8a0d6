kind: plan
name: edge_continuous
description: >
  Sec. 4.3: continuous edge following from a coarse prior. find_edge touches the box's face,
  palpates across it to its edge and puts the pad across the edge; the skill then aligns the
  pad on the edge and follows it under the force + tactile control cascade to the first
  corner, back, and on to the opposite corner; it fits the edge through its edge contacts.
robot: iiwa
scene: box_edge_tilted
seed: 0
limits: {max_sim_time_s: 200, force_limit_n: 20}
tree:
  sequence:
    memory: true
    children:
      - skill: find_edge
        name: find the edge from a coarse prior
        params:
          region_center: [0.57, 0.08, 0.27]   # a coarse prior: ~3x the box's extent, centre off the box's
          region_size: [0.9, 0.9, 0.75]
          tilt_deg: 0.0
      - timeout:
          sim_time_s: 120
          child:
            skill: continuous_edge_follow
            params: {force_n: 6.0, force_tol_n: 1.5, speed_m_s: 0.04, max_length_m: 0.5,
                     both_directions: true}
      - condition: "n_edges >= 1"
        name: edge found?
