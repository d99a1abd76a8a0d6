kind: skill
name: discrete_edge_track
description: >
  Track an edge point by point (seed 003, 4.2, Fig. 7), four main states: (1) first contact
  and contact side — move along the pad normal until contact, press, record, depart (a
  first contact that presses the face beside the edge, its imprint bounded by the edge, is
  no edge point: the pad turns over that edge by turn_deg and touches again; a later one
  turns the approach of the following steps the same way);
  (2) align the pad's long side with the edge (the tactile imprint's angle; with two
  contacts, the line through them); (3) repeat collect / depart / evaluate / correct — step
  along the edge estimate (the correction), approach, press, collect the contact with its
  alignment scores (XY, Z; 2-Point and Local), depart — until the tactile sensor sees the
  edge end on the pad (a corner) or no contact is found within the travel (the only corner
  the F/T sensor can see) or the press is pushed sideways (oblique) while the tactile image
  does not show the edge running on under the pad (with it, edge_under_pad, the contact is
  recorded and the track goes on: a pad rolled near one face meets that face mid-edge);
  (4) at the first corner reverse and jump to the other end, at the second stop; the edge segment is fitted through the contacts. sensors selects the haptic
  mode: ts (tactile only), fts (F/T only: the pad stays pitched by fts_tilt_deg so the edge
  touches its trailing border, where an F/T contact is localised) or combined (F/T contacts
  while the tactile sensor is blind above the critical angle, TS once the pad is aligned).
  A TS-contact whose imprint is cut off by a long side of the taxel array (its centre of
  pressure clamped onto the outermost row: the edge lies there or beyond, or the pad's
  border presses a face beside it) is recorded as a bound (features.border_bound, sigma out
  to the pad border plus a pitch): the next correction moves the pad centre at least onto
  the old pad's border line on that side, and the edge estimate uses bounds only until two
  contacts locate the edge (with one, its imprint's direction).
type: discrete
params:
  sensors: {type: str, choices: [combined, ts, fts], default: combined, description: "which sensors make contacts (seed 003, 4.2.2-4.2.3)"}
  step_m: {type: float, unit: m, default: 0.01, min: 0.002, max: 0.1, description: "step along the edge between contacts"}
  force_n: {type: float, unit: N, default: 8.0, min: 0.5, max: 40.0, description: "press force at each contact"}
  depart_m: {type: float, unit: m, default: 0.01, min: 0.002, max: 0.05, description: "back-off from the edge between contacts"}
  max_contacts: {type: int, default: 40, min: 2, max: 1000, description: "stop after this many contacts"}
  both_directions: {type: bool, default: true, description: "reverse at the first corner and track to the second"}
  max_travel_m: {type: float, unit: m, default: 0.05, min: 0.005, max: 0.5, description: "travel of the first approach"}
  speed_m_s: {type: float, unit: m/s, default: 0.02, min: 0.002, max: 0.1, description: "approach speed"}
  move_speed_m_s: {type: float, unit: m/s, default: 0.05, min: 0.005, max: 0.3, description: "speed of the steps between contacts"}
  fts_tilt_deg: {type: float, unit: deg, default: 10.0, min: 0.0, max: 30.0, description: "with sensors: fts, pitch of the pad against the edge"}
  window: {type: int, default: 0, min: 0, max: 1000, description: "local edge estimate over the last n contacts (0: all)"}
  partial_ok: {type: bool, default: false, description: "reaching max_contacts before the edge's ends is a success (a partial edge: e.g. two contacts to align on); else a failure that still publishes the segment"}
  max_face_contacts: {type: int, default: 2, min: 1, max: 100, description: "fail after this many face contacts in a row (the pad left the edge)"}
  max_turns: {type: int, default: 2, min: 0, max: 5, description: "a contact that presses the face beside the edge (its imprint bounded by the edge) turns the pad over the edge by turn_deg (the first contact then touches again), at most this often in the whole track"}
  turn_deg: {type: float, unit: deg, default: 15.0, min: 1.0, max: 45.0, description: "turn of the pad over the edge after such a face contact"}
  max_rms_m: {type: float, unit: m, default: 0.005, min: 0.0005, max: 0.05, description: "the edge contacts must lie on one line within this rms (F/T-only tracking: twice this)"}
vars:
  tilt: 0.0
  turns: 0
  face_run: 0
  end_source: no_contact
outputs: [contacts, edges, corners, scores]
states:
  first_contact:
    do:
      - set_sensors: {mode: $sensors}
      - guarded_move: {max_travel_m: $max_travel_m, speed_m_s: $speed_m_s}
      - {press_to_force: {force_n: $force_n}, if: found}
      - {record_contact: {evidence: true}, if: found}
      - {depart: {distance_m: $depart_m}, if: found}
    set:
      tilt: "fts_tilt_deg if sensors == 'fts' else 0.0"
    transitions:
      - {when: failed, goto: failure}
      - {when: "not found", goto: failure, reason: "no contact within max_travel_m"}
      - {when: "'face_contact' in events and turns < max_turns", goto: turn_over}
      - {when: "'face_contact' in events", goto: failure, reason: "the first contact is a face contact, not an edge (put the pad across an edge first: find_edge)"}
      - {when: "n_contacts == 0", goto: failure, reason: "the object was felt but no sensor localised the contact"}
      - {goto: align}
  turn_over:
    # the pad lay too flat on the face beside the edge: turn it over the edge its imprint
    # showed, and touch again (the face contact stays a face contact, never an edge point)
    do:
      - turn_over_edge: {angle_deg: $turn_deg, clearance_m: $depart_m}
    set:
      turns: "turns + 1"
    transitions:
      - {when: failed, goto: failure}
      - {when: "'no_edge_seen' in events", goto: failure, reason: "the first contact is a face contact, not an edge (put the pad across an edge first: find_edge)"}
      - {when: "'unreachable' in events", goto: failure, reason: "the first contact is a face contact beside the edge, and the arm cannot turn the pad over the edge there"}
      - {goto: first_contact}
  align:
    do:
      - align_to_edge_estimate: {tilt_deg: $tilt, window: $window}
    transitions:
      - {when: failed, goto: failure}
      - {goto: collect}
  collect:
    do:
      - step_along_edge: {step_m: $step_m, clearance_m: $depart_m, tilt_deg: $tilt, window: $window, speed_m_s: $move_speed_m_s}
      - guarded_move: {max_travel_m: "$3 * depart_m", speed_m_s: $speed_m_s}
      - {press_to_force: {force_n: $force_n}, if: found}
      # a press pushed sideways ends the edge only when the tactile image does not show the
      # edge running on under the pad (a pad rolled near one face meets it mid-edge too)
      - {edge_under_pad: {}, if: "found and 'oblique' in events"}
      - {record_contact: {evidence: true}, if: "found and ('oblique' not in events or 'edge_under_pad' in events)"}
      - {detect_corner: {}, if: "found and sensors != 'fts' and 'face_contact' not in events"}
      - depart: {distance_m: $depart_m}
      # pressing the face beside the edge: turn the pad over the edge its imprint shows
      - {turn_over_edge: {angle_deg: $turn_deg, clearance_m: $depart_m}, if: "'face_contact' in events and turns < max_turns"}
    set:
      face_run: "face_run + 1 if 'face_contact' in events else 0"
      turns: "turns + 1 if 'turned' in events else turns"
      end_source: "'oblique' if 'oblique' in events else 'no_contact'"
    transitions:
      - {when: failed, goto: failure}
      - {when: "face_run >= max_face_contacts", goto: failure, reason: "the pad pressed a face, not the edge, max_face_contacts times in a row: it left the edge"}
      - {when: "'stalled' in events", goto: failure, reason: "no progress along the edge"}
      - {when: "not found or ('oblique' in events and 'edge_under_pad' not in events)", goto: end_of_edge}
      - {when: "'recorded' not in events", goto: failure, reason: "the edge was felt but no sensor localised the contact (tactile sensor above its critical angle?)"}
      - {when: corner, goto: corner}
      - {when: "n_contacts >= max_contacts and partial_ok", goto: finish}
      - {when: "n_contacts >= max_contacts", goto: partial}
      - {goto: collect}
  end_of_edge:
    do:
      - mark_corner: {source: $end_source, extend_m: "$step_m / 2"}
    transitions:
      - {goto: corner}
  corner:
    transitions:
      - {when: "n_corners >= 2 or not both_directions", goto: finish}
      - {goto: reverse}
  reverse:
    do:
      - reverse_direction: {}
      - depart: {distance_m: $depart_m}
    transitions:
      - {goto: collect}
  partial:
    # out of contacts before the edge's ends: the segment fitted so far is published, but the
    # skill does not claim the edge (its length is unknown)
    do:
      - fit_edge: {max_rms_m: "$2 * max_rms_m if sensors == 'fts' else max_rms_m"}
    transitions:
      - {when: failed, goto: failure}
      - {goto: failure, reason: "max_contacts reached before both ends of the edge were found: a partial edge"}
  finish:
    do:
      - fit_edge: {max_rms_m: "$2 * max_rms_m if sensors == 'fts' else max_rms_m"}
    transitions:
      - {when: failed, goto: failure}
      - {when: "event == 'edge'", goto: success}
      - {goto: failure, reason: "too few contacts for an edge"}
