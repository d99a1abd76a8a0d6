kind: skill
name: probe_region
description: >
  Explore regions along an approach vector (seed 002, sec. 4): for each point on a region's
  plane, put the pad start_offset_m before it, its normal along the approach vector, and move
  along the vector. Contact within cavity_travel_m past the plane: a surface; contact
  deeper: a cavity; the whole max_travel_m past the plane without contact: a hole. On a
  contact the pad presses to force_n before the contact is recorded (the guarded move stops
  at the first tactile frame, ~0.1 N, which the pad loses again within a few frames as the
  arm stops). The pad backs out along the same vector before moving on.
type: discrete
params:
  points: {type: list, default: [], description: "points on the regions' plane, [[x, y, z], ...] (world)"}
  approach: {type: vec3, nonzero: true, default: [0.0, 0.0, -1.0], description: "approach vector (world), the plane's inward normal"}
  start_offset_m: {type: float, unit: m, default: 0.03, min: 0.0, max: 0.3, description: "start this far before the plane"}
  max_travel_m: {type: float, unit: m, default: 0.06, min: 0.005, max: 0.5, description: "travel past the plane before declaring a hole"}
  cavity_travel_m: {type: float, unit: m, default: 0.02, min: 0.001, max: 0.5, description: "contact deeper than this past the plane is a cavity"}
  speed_m_s: {type: float, unit: m/s, default: 0.02, min: 0.001, max: 0.1, description: "approach speed"}
  force_n: {type: float, unit: N, default: 2.0, min: 0.2, max: 40.0, description: "force that counts as contact"}
vars:
  i: 0
  classes: []
outputs: [contacts, regions, classes]
states:
  check:
    transitions:
      - {when: "len(points) == 0", goto: failure, reason: "no points to probe"}
      - {goto: probe}
  probe:
    do:
      - move_above: {point: "$points[i]", direction: $approach, offset_m: $start_offset_m}
      - guarded_move: {direction_world: $approach, max_travel_m: "$start_offset_m + max_travel_m", speed_m_s: $speed_m_s, stop_force_n: $force_n}
      - classify_region: {plane_offset_m: $start_offset_m, cavity_travel_m: $cavity_travel_m, point: "$points[i]"}
      - {press_to_force: {force_n: $force_n}, if: found}
      - {record_contact: {edge: false}, if: found}
      - move_above: {point: "$points[i]", direction: $approach, offset_m: $start_offset_m}
    set:
      classes: "classes + [[e for e in events if e in ('surface', 'hole', 'cavity')][0]]"
    transitions:
      - {when: failed, goto: failure}
      - {when: "i + 1 >= len(points)", goto: success}
      - {goto: probe, set: {i: "i + 1"}}
