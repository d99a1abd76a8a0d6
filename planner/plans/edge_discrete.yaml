kind: plan
name: edge_discrete
description: >
  Sec. 4.2.2: discrete edge tracking from a coarse prior (find_edge puts the pad across the box's edge) with the pad tilted 10 deg towards the edge (below the
  critical angle, so TS-contacts from the start). After tracking, the planner evaluates
  the alignment; when the local Z score is poor it tracks once more from where it stands.
robot: iiwa
scene: box_edge_tilted
sensors: {tactile: wts0614, force_torque: ftc50_40}
seed: 0
limits: {max_sim_time_s: 400, force_limit_n: 20}
blackboard:
  z_threshold: 8.0     # local Z score (0-10) that counts as aligned
tree:
  sequence:
    memory: true
    children:
      - skill: find_edge
        name: find the edge from a coarse prior
        params:
          region_center: [0.57, 0.08, 0.27]   # a coarse prior: ~3x the box's extent, centre off the box's
          region_size: [0.9, 0.9, 0.75]
          tilt_deg: 10.0
      - retry:
          name: track until aligned
          attempts: 2
          child:
            sequence:
              memory: true
              children:
                - timeout:
                    sim_time_s: 250
                    child:
                      skill: discrete_edge_track
                      params: {sensors: combined, step_m: 0.01, force_n: 8.0, max_contacts: 100}
                - condition: "scores.z_local is not None and scores.z_local >= z_threshold"
                  name: aligned?
