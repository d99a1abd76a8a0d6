kind: skill
name: palpate
description: >
  Touch the object at given points or on a grid (seed 003, 2.2.1: a palpation sequence):
  for each point, put the pad a stand-off before it with its normal along the direction,
  move in until contact, press, record the contact and depart. Points without contact are
  listed in 'missed'.
type: discrete
params:
  points: {type: list, default: [], description: "world points to touch, [[x, y, z], ...]"}
  grid: {type: dict, default: {}, description: "a grid in the world x-y plane, {origin: [x, y, z], spacing_m: [dx, dy], n: [nx, ny]} (added to points)"}
  direction: {type: vec3, nonzero: true, default: [0.0, 0.0, -1.0], description: "approach direction in the world"}
  offset_m: {type: float, unit: m, default: 0.03, min: 0.0, max: 0.3, description: "stand-off before each point"}
  max_travel_m: {type: float, unit: m, default: 0.06, min: 0.001, max: 0.5, description: "travel past the stand-off before giving up on a point"}
  speed_m_s: {type: float, unit: m/s, default: 0.02, min: 0.001, max: 0.1, description: "approach speed"}
  force_n: {type: float, unit: N, default: 4.0, min: 0.5, max: 40.0, description: "press force"}
  depart_m: {type: float, unit: m, default: 0.02, min: 0.0, max: 0.3, description: "back-off after each touch"}
  lift_m: {type: float, unit: m, default: 0.02, min: 0.0, max: 0.3, description: "move between points this far above the higher one (0: straight)"}
vars:
  pts: "$points + grid_points(grid)"
  i: 0
  missed: []
outputs: [contacts, missed]
states:
  check:
    transitions:
      - {when: "len(pts) == 0", goto: failure, reason: "no points to palpate (give points or grid)"}
      - {goto: touch}
  touch:
    do:
      - move_above: {point: "$pts[i]", direction: $direction, offset_m: $offset_m, lift_m: $lift_m}
      - guarded_move: {direction_world: $direction, max_travel_m: "$offset_m + max_travel_m", speed_m_s: $speed_m_s}
      - {press_to_force: {force_n: $force_n}, if: found}
      - {record_contact: {edge: false}, if: found}
      - depart: {distance_m: $depart_m}
    set:
      missed: "missed if 'recorded' in events else missed + [i]"
    transitions:
      - {when: "failed", goto: failure}
      - {when: "i + 1 >= len(pts)", goto: success}
      - {goto: touch, set: {i: "i + 1"}}
