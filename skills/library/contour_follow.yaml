kind: skill
name: contour_follow
description: >
  Follow the contour of an object standing on the table, collecting contacts for
  recognition (the continuous cascade of seed 003 used for contour following): the pad
  presses the object's side wall (held upright, for a tall object) or the top edge of its
  side wall (pad normal tilted down towards the wall, for a short one the arm cannot reach
  beside); the force loop holds the pressure and a zero-torque term turns the pad about
  the world's vertical axis (the extrusion axis) so the centre of pressure stays at the
  pad's centre along its x axis (tactile CoP; the F/T CoP while the tactile sensor is
  blind), which keeps the pad tangent to flat and curved sides and pivots it round convex
  corners; the feed moves it along the contour (paused while the contact is far
  off-centre) for max_length_m.
type: continuous
params:
  force_n: {type: float, unit: N, default: 5.0, min: 0.5, max: 40.0, description: "normal force held on the wall"}
  force_tol_n: {type: float, unit: N, default: 1.5, min: 0.1, max: 10.0, description: "the tactile loop and the feed run while the force is this close"}
  speed_m_s: {type: float, unit: m/s, default: 0.01, min: 0.001, max: 0.05, description: "feed speed along the wall"}
  max_length_m: {type: float, unit: m, default: 0.3, min: 0.01, max: 5.0, description: "stop after this path of the pad"}
  max_travel_m: {type: float, unit: m, default: 0.05, min: 0.005, max: 0.5, description: "travel of the first approach"}
  approach_speed_m_s: {type: float, unit: m/s, default: 0.02, min: 0.002, max: 0.1, description: "approach speed"}
  centre_gain_per_s: {type: float, unit: 1/s, default: 1.5, min: 0.0, max: 10.0, description: "the pad slides along x to bring the tactile CoP back to its centre at this rate (keeps a corner on the taxels while the pad pivots round it)"}
outputs: [contacts, phases]
controller:
  force: {setpoint_n: $force_n, tolerance_n: $force_tol_n, gain_m_s_per_n: 0.004, max_speed_m_s: 0.01}
  tactile:
    - {feature: cop_x, setpoint: 0.0, gain: -8.0, twist: wz_w, max: 0.3, tolerance: 0.002}
    - {feature: ft_cop_x, setpoint: 0.0, gain: -8.0, twist: wz_w, max: 0.3, requires: no_ts}
    - {feature: cop_x, setpoint: 0.0, gain: $centre_gain_per_s, twist: vx, max: 0.01}
  feed: {speed_m_s: $speed_m_s, max_edge_angle_deg: 90.0, max_offset_m: 1.0, gate: {cop_x: 0.008}}
  stop: {contact_lost_s: 0.5, max_travel_m: $max_length_m, timeout_s: 300.0, aligned_for_s: 0.2}
  sample_every_m: 0.005
  phases:
    - name: approach
      do:
        - guarded_move: {max_travel_m: $max_travel_m, speed_m_s: $approach_speed_m_s}
      fail_on: [no_contact]
    - {name: align, until: [aligned], fail_if: [contact_lost], timeout_s: 4.0, sample: false, next: {timeout: follow}}
    - {name: follow, feed: 1, until: [travel], fail_if: [contact_lost, timeout]}
    - name: finish
      do:
        - depart: {distance_m: 0.01}
