kind: skill
name: continuous_edge_follow
description: >
  Follow an edge without leaving it (seed 003, 4.3; the cascade of Fig. 2): approach until
  contact; align — the force loop holds the pressure, the tactile loop centres the edge
  (CoP y), turns the pad to it (edge angle) and levels it along the edge with the ZMP
  feature, which also works when the edge covers only part of the pad (seed 001), while the
  F/T centre of pressure levels it when the tactile sensor is still blind; follow the edge
  to its first corner; return to the start and follow it the other way to the second corner.
  First (room_m), where the arm would meet a joint limit following the pad's long side from
  the configuration it is in, it changes to one that follows the whole way.
type: continuous
params:
  force_n: {type: float, unit: N, default: 6.0, min: 0.5, max: 40.0, description: "normal force held while following"}
  force_tol_n: {type: float, unit: N, default: 1.5, min: 0.1, max: 10.0, description: "the tactile loop and the feed run while the force is this close"}
  speed_m_s: {type: float, unit: m/s, default: 0.04, min: 0.001, max: 0.05, description: "feed speed along the edge (while the force is in band and the pad on the edge)"}
  max_length_m: {type: float, unit: m, default: 0.5, min: 0.01, max: 5.0, description: "stop a follow phase after this path length"}
  both_directions: {type: bool, default: true, description: "return to the start and follow the other way"}
  max_travel_m: {type: float, unit: m, default: 0.05, min: 0.005, max: 0.5, description: "travel of the first approach"}
  approach_speed_m_s: {type: float, unit: m/s, default: 0.02, min: 0.002, max: 0.1, description: "approach speed"}
  return_speed_m_s: {type: float, unit: m/s, default: 0.2, min: 0.01, max: 0.5, description: "speed of the move back to the start (off the object)"}
  edge_model: {type: str, choices: [line, curve], default: line, description: "the edge fitted at the end: a line (its contacts must lie on one within 5 mm rms), or a curve (a bent bar: each contact within 5 mm of its neighbours' chord)"}
  align_time_s: {type: float, unit: s, default: 6.0, min: 0.5, max: 60.0, description: "give up aligning after this long"}
  room_m: {type: float, unit: m, default: 0.3, min: 0.0, max: 1.0, description: "before the approach, put the arm in a configuration from which it follows this far along the pad's long side each way (room_along_edge: the follow stays in the configuration it starts in); 0: as it is"}
outputs: [contacts, corners, edges, phases]
controller:
  force: {setpoint_n: $force_n, tolerance_n: $force_tol_n, gain_m_s_per_n: 0.004, max_speed_m_s: 0.01}
  tactile:
    - {feature: cop_y, setpoint: 0.0, gain: 4.0, twist: vy, max: 0.01, tolerance: 0.001}
    - {feature: edge_angle, setpoint: 0.0, gain: 3.0, twist: wz, max: 0.4, tolerance: 0.035}
    - {feature: zmp_x, setpoint: 0.0, gain: 60.0, twist: wy, max: 0.25, tolerance: 0.0006}
    - {feature: ft_cop_x, setpoint: 0.0, gain: 8.0, twist: wy, max: 0.25, requires: no_ts}
  feed: {speed_m_s: $speed_m_s, max_edge_angle_deg: 8.0, max_offset_m: 0.004}
  stop: {contact_lost_s: 0.3, max_travel_m: $max_length_m, timeout_s: 120.0, aligned_for_s: 0.3}
  sample_every_m: 0.005
  phases:
    - name: room
      if: room_m > 0
      do:
        - room_along_edge: {along_m: $room_m}
    - name: approach
      do:
        - guarded_move: {max_travel_m: $max_travel_m, speed_m_s: $approach_speed_m_s}
      fail_on: [no_contact]
    - {name: align, until: [aligned], fail_if: [contact_lost, timeout], timeout_s: $align_time_s, save_pose: start, sample: false}
    - {name: follow, feed: 1, until: [corner, contact_lost, travel], fail_if: [timeout]}
    - name: return
      if: both_directions
      do:
        - depart: {distance_m: 0.01}
        - move_to: {pose: start, offset_tool_m: [0.0, 0.0, -0.01], speed_m_s: $return_speed_m_s}
        - guarded_move: {max_travel_m: 0.03, speed_m_s: $approach_speed_m_s}
      fail_on: [no_contact]
    - {name: follow_back, if: both_directions, feed: -1, until: [corner, contact_lost, travel], fail_if: [timeout]}
    - name: finish
      do:
        - depart: {distance_m: 0.01}
        - fit_edge: {model: $edge_model}
