kind: plan
name: bent_bar
description: >
  Continuous edge following along the top edge of the bar bent by 45 deg (radius 0.25 m):
  approach from 2 cm above the middle of its first straight part (the iiwa's home pose is beside
  the bar and below its top edge: approaching from there, the forearm lands on the bar), zero-force
  align, follow the curving edge in both directions.
robot: iiwa
scene: bent_bar
seed: 0
limits: {max_sim_time_s: 300, force_limit_n: 20}
tree:
  sequence:
    memory: true
    children:
      - skill: approach
        params:
          # above the first straight part, which runs from (0.5, 0.2) to (0.5, 0.1), top edge z 0.315
          start_pose: {xyz: [0.5, 0.15, 0.335], rpy_deg: [180, 0, 180]}
          direction: [0, 0, -1]
          max_travel_m: 0.15
          force_n: 2.0
      - skill: zero_force_align
        params: {force_n: 6.0, max_time_s: 5.0}
      - timeout:
          sim_time_s: 240
          child:
            skill: continuous_edge_follow
            params: {force_n: 6.0, force_tol_n: 1.5, speed_m_s: 0.01, max_length_m: 0.8,
                     both_directions: true}
      - condition: "n_contacts >= 2"
