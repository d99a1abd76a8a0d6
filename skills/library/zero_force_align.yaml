kind: skill
name: zero_force_align
description: >
  Align the pad flush with a surface by zero-force (zero-torque) control (seed 003, 4.3-4.4:
  the fast alignment of the continuous skill): move along the pad normal until contact,
  then press at force_n while rotating the pad until the F/T torques about its centre
  vanish; the surface normal is the pad normal then.
type: discrete
params:
  force_n: {type: float, unit: N, default: 6.0, min: 0.5, max: 40.0, description: "normal force held while aligning"}
  max_time_s: {type: float, unit: s, default: 5.0, min: 0.1, max: 60.0, description: "give up after this long"}
  torque_tol_nm: {type: float, unit: N m, default: 0.01, min: 0.0005, max: 1.0, description: "aligned when |m_x| and |m_y| about the pad centre stay below this"}
  axes: {type: list, default: [x, y], description: "pad axes to rotate about ([y] levels the pad along an edge)"}
  max_travel_m: {type: float, unit: m, default: 0.05, min: 0.001, max: 0.5, description: "travel of the approach"}
  speed_m_s: {type: float, unit: m/s, default: 0.02, min: 0.001, max: 0.1, description: "approach speed"}
  depart_m: {type: float, unit: m, default: 0.0, min: 0.0, max: 0.2, description: "back-off at the end (0 stays in contact)"}
vars:
  normal: []
outputs: [contacts, normal]
states:
  approach:
    do:
      - guarded_move: {max_travel_m: $max_travel_m, speed_m_s: $speed_m_s}
    transitions:
      - {when: failed, goto: failure}
      - {when: "not found", goto: failure, reason: "no contact within max_travel_m"}
      - {goto: align}
  align:
    do:
      - zero_force_align: {force_n: $force_n, max_time_s: $max_time_s, torque_tol_nm: $torque_tol_nm, axes: $axes}
      - {record_contact: {edge: false}, if: "event == 'aligned'"}
    set:
      normal: "contact.normal if contact else []"
    transitions:
      - {when: failed, goto: failure}
      - {when: "'aligned' not in events", goto: failure, reason: "the torques did not vanish within max_time_s"}
      - {goto: depart}
  depart:
    do:
      - {depart: {distance_m: $depart_m}, if: "depart_m > 0"}
    transitions:
      - {goto: success}
