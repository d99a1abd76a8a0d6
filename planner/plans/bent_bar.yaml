kind: plan
name: bent_bar
description: >
  Continuous edge following along the top edge of the bar bent by 45 deg (radius 0.25 m),
  from a coarse prior: the bar is somewhere in a 0.6 x 0.8 x 0.4 m box above the table.
  find_edge backs off upwards from the home pose (beside the bar and below its top edge),
  enters the region from above and comes down on the bar's top: a line narrower than the
  pad, which is the edge itself; the pad is put along it. The skill then follows the curving
  edge in both directions and fits it through its edge contacts.
robot: iiwa
scene: bent_bar
seed: 0
limits: {max_sim_time_s: 300, force_limit_n: 20}
tree:
  sequence:
    memory: true
    children:
      - skill: find_edge
        name: find the bar's edge from a coarse prior
        params:
          region_center: [0.52, 0.15, 0.3]
          region_size: [0.6, 0.8, 0.4]
      - timeout:
          sim_time_s: 240
          child:
            skill: continuous_edge_follow
            params: {force_n: 6.0, force_tol_n: 1.5, speed_m_s: 0.01, max_length_m: 0.8,
                     both_directions: true, edge_model: curve, room_m: 0.0}
      - condition: "n_edges >= 1"
        name: edge found?
