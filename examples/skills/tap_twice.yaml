kind: skill
name: tap_twice
description: >
  An example of a skill of your own (README, "Writing and testing a skill"): put the pad a
  stand-off before a world point, move along the direction until it touches something,
  press, keep the contact, back off, and do it again; succeed after `taps` contacts, fail
  with a reason if nothing is there.
type: discrete
params:
  point: {type: vec3, description: "world point to tap (required)"}
  direction: {type: vec3, nonzero: true, default: [0.0, 0.0, -1.0], description: "approach direction in the world"}
  reach_m: {type: float, unit: m, default: 0.05, min: 0.001, max: 0.3, description: "travel before giving up"}
  force_n: {type: float, unit: N, default: 4.0, min: 0.5, max: 20.0, description: "press force"}
  taps: {type: int, default: 2, min: 1, max: 20, description: "contacts to collect"}
vars: {n: 0}
outputs: [contacts, n]
states:
  start:
    do:
      - move_above: {point: $point, direction: $direction, offset_m: 0.02}
    transitions:
      - {goto: approach}
  approach:
    do:
      - guarded_move: {direction_world: $direction, max_travel_m: $reach_m, speed_m_s: 0.02}
    transitions:
      - {when: "not found", goto: failure, reason: "nothing within reach_m"}
      - {goto: press}
  press:
    do:
      - press_to_force: {force_n: $force_n}
      - record_contact: {edge: false}
      - depart: {distance_m: 0.01}
    set: {n: "n + 1"}
    transitions:
      - {when: "n >= taps", goto: success}
      - {goto: approach}
