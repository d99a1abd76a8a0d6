kind: plan
name: edge_continuous
description: >
  Sec. 4.3: continuous edge following. Approach, align the pad to the edge by zero-force
  (zero-torque) control, then follow the edge under the force + tactile control cascade to
  the first corner, back, and on to the opposite corner.
robot: iiwa
scene: box_edge_tilted
seed: 0
limits: {max_sim_time_s: 200, force_limit_n: 20}
tree:
  sequence:
    memory: true
    children:
      - skill: approach
        params: {direction: [0, 0, -1], max_travel_m: 0.15, force_n: 2.0}
      - retry:
          attempts: 2
          child:
            skill: zero_force_align
            params: {force_n: 6.0, max_time_s: 5.0, torque_tol_nm: 0.01}
      - timeout:
          sim_time_s: 120
          child:
            skill: continuous_edge_follow
            params: {force_n: 6.0, force_tol_n: 1.5, speed_m_s: 0.04, max_length_m: 0.5,
                     both_directions: true}
      - condition: "n_contacts >= 2"
