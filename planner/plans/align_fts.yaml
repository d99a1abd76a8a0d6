kind: subtree
name: align_fts
description: >
  Make sure the pad is aligned to the edge well enough for the tactile sensor: if the
  latest local Z score already passes, do nothing; else collect two FTS-contacts (the F/T
  sensor localises contacts on the pad border at any angle, sec. 4.2.2) and let the skill
  rotate the pad onto the edge estimate they give.
blackboard:
  z_threshold: 8.0
tree:
  selector:
    name: aligned for TS?
    memory: true
    children:
      - condition: "scores.z_local is not None and scores.z_local >= z_threshold"
        name: TS alignment ok
      - timeout:
          sim_time_s: 60
          child:
            skill: discrete_edge_track
            name: align from two FTS-contacts
            params: {sensors: fts, max_contacts: 2, both_directions: false, step_m: 0.01, partial_ok: true}
