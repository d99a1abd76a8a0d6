kind: plan
name: combined_25deg
description: >
  Sec. 4.2.3: from a coarse prior, find_edge puts the pad across the box's edge tilted 25 deg, above the critical angle (about 18 deg), so
  the tactile sensor sees nothing and the first contacts are FTS-contacts. Discrete edge
  tracking with both sensors aligns the pad from its FTS-contacts itself and the tactile
  sensor takes over (TS-contacts) within the same run, keeping the edge estimate it aligned
  to (a separate FTS alignment skill first would cost two more FTS-contacts and leave the
  tracking skill to restart its estimate). After each tracking run the planner evaluates the
  alignment; if the local Z score fell below the threshold it realigns from two FTS-contacts
  (align_fts) and tracks again (up to three rounds). The first tracking touch may land
  the pad's trailing corner beside the edge, a TS-contact cut off by the taxel array's side
  (a bound: the pad moves over by half its width); FTS-contacts then find the edge on the
  pad border and the tactile sensor takes over (explore bench combined: kinds BFFTT...,
  contact_error_mm against the box's edges).
robot: iiwa
scene: box_edge_tilted
sensors: {tactile: wts0614, force_torque: ftc50_40}
seed: 0
limits: {max_sim_time_s: 500, force_limit_n: 20}
blackboard:
  z_threshold: 8.0      # local Z score (0-10) that lets the tactile sensor track
  min_ts_contacts: 2    # TS-contacts that show the tactile sensor took over
tree:
  sequence:
    name: combined edge exploration
    memory: true
    children:
      - skill: find_edge
        name: find the edge from a coarse prior
        params:
          region_center: [0.57, 0.08, 0.27]   # a coarse prior: ~3x the box's extent, centre off the box's
          region_size: [0.9, 0.9, 0.75]
          tilt_deg: 25.0
      - retry:
          name: realign and track
          attempts: 3
          child:
            sequence:
              memory: true
              children:
                - selector:
                    name: first round, or realign
                    memory: true
                    children:
                      - condition: "scores.z_local is None"
                        name: no tracking run yet (the tracking skill aligns itself)
                      - include: align_fts
                - timeout:
                    sim_time_s: 300
                    child:
                      skill: discrete_edge_track
                      name: track with TS + FTS
                      params: {sensors: combined, step_m: 0.01, force_n: 8.0, max_contacts: 100,
                               both_directions: true}
                - condition: >-
                    n_ts >= min_ts_contacts and scores.z_local is not None
                    and scores.z_local >= z_threshold
                  name: TS took over and stayed aligned?
