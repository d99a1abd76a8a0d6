kind: skill
name: approach
description: >
  First contact and its side (seed 003, 4.2.1, the first state of edge tracking): from a
  start pose (or where the pad is), turn the pad normal to a world direction, back off, and
  move along the direction until the F/T or the tactile sensor feels the object; build up a
  small force, record the contact (TS inside the pad, FTS on its border, with the side) and
  depart.
type: discrete
params:
  direction: {type: vec3, nonzero: true, default: [0.0, 0.0, -1.0], description: "approach direction in the world; the pad normal is turned to it"}
  start_pose: {type: pose, default: null, description: "pad pose to start from, {xyz: [x, y, z], rpy_deg: [r, p, y]}; null: the current one"}
  start_offset_m: {type: float, unit: m, default: 0.0, min: 0.0, max: 0.5, description: "back off this far against the direction before approaching"}
  tilt_deg: {type: float, unit: deg, default: 0.0, min: -60, max: 60, description: "pad tilt about its y axis"}
  max_travel_m: {type: float, unit: m, default: 0.15, min: 0.001, max: 1.0, description: "give up after this travel"}
  speed_m_s: {type: float, unit: m/s, default: 0.02, min: 0.001, max: 0.1, description: "approach speed"}
  force_n: {type: float, unit: N, default: 2.0, min: 0.2, max: 40.0, description: "force built up at the contact"}
  depart_m: {type: float, unit: m, default: 0.01, min: 0.0, max: 0.2, description: "back-off after the contact (0 stays in contact)"}
vars:
  side: ""
  kind: ""
  contact_point: []
outputs: [contacts, side, kind, contact_point]
states:
  prepare:
    do:
      - move_to: {pose: $start_pose}
      - move_above: {direction: $direction, offset_m: $start_offset_m, tilt_deg: $tilt_deg}
    transitions:
      - {when: failed, goto: failure}
      - {goto: approach}
  approach:
    do:
      - guarded_move: {direction_world: $direction, max_travel_m: $max_travel_m, speed_m_s: $speed_m_s, stop_force_n: 0.8}
    transitions:
      - {when: "not found", goto: failure, reason: "no contact within max_travel_m"}
      - {goto: press}
  press:
    do:
      - press_to_force: {force_n: $force_n}
      - record_contact: {edge: false}
    set:
      side: "contact.side if contact else ''"
      kind: "contact.kind if contact else ''"
      contact_point: "contact.position if contact else []"
    transitions:
      - {when: "'recorded' not in events", goto: failure, reason: "the F/T sensor felt the object but no sensor localised the contact"}
      - {goto: depart}
  depart:
    do:
      - {depart: {distance_m: $depart_m}, if: "depart_m > 0"}
    transitions:
      - {goto: success}
