kind: skill
name: find_edge
description: >
  Find an edge from a coarse prior and put the pad across it, ready for an edge skill (the
  prior a user has: a region of the world the object is in, maybe a rough edge direction;
  never the edge's pose). Enter the region along the approach direction, touch the object,
  press and level the pad flush on the face (zero-force alignment: the face's normal; where
  the contact force leans 30 deg or more across the pad, the face is steep across it and the
  pad is first turned a quarter round and touches again, so that the sensor housing, wider
  than the pad, does not meet the face), then
  palpate across the face (its plane, towards the robot, or across edge_hint) until the
  tactile image shows the face's boundary inside the pad (a pressed surface bounded by an
  edge: seed 000's edge feature; confirmed by a second touch with the pad moved 6 mm across
  it, since a pad not flush on the face presses a band bounded by a line that moves with the
  pad) or a touch misses the face (then the step is halved
  between the last face touch and the miss). Finally turn the pad's long side along the
  edge, its normal across_deg over the edge from the face (only the edge line touches), and
  pitch it by tilt_deg for the tracking skill. The first touch is compliant (impedance):
  where the sensor housing, wider than the pad, meets the object beside the pad it stops
  blocked at a few N and is made again beside it, on the side the push came from (sidestep,
  twice at most). Fails with its reason when the region holds
  nothing along the approach, the first touch is no face, or the scan leaves the region
  with the face still under the pad. The edge found is output as edge_prior (point,
  direction, face normal, outward, source: imprint, line, border or bracket): a start, not an
  estimate.
type: discrete
params:
  region_center: {type: list, default: [], description: "centre [x, y, z] of the region the object is in (world, m); []: below the pad along the approach"}
  region_size: {type: vec3, unit: m, default: [0.5, 0.5, 0.5], description: "size of the region (an axis-aligned box in the world)"}
  approach: {type: vec3, nonzero: true, default: [0.0, 0.0, -1.0], description: "direction the object is touched along (world)"}
  approach_auto: {type: bool, default: true, description: "where the arm reaches no entry along approach, try down-and-away from the robot at 45 deg, then level away from it"}
  edge_hint: {type: list, default: [], description: "rough direction [x, y, z] of the edge wanted (world); []: the face's edge towards the robot"}
  toward: {type: vec3, unit: m, default: [0.0, 0.0, 0.0], description: "without edge_hint, scan the face towards this world point (the robot base)"}
  step_m: {type: float, unit: m, default: 0.02, min: 0.005, max: 0.1, description: "step across the face between touches"}
  force_n: {type: float, unit: N, default: 3.0, min: 0.5, max: 20.0, description: "press force of a touch"}
  align_time_s: {type: float, unit: s, default: 10.0, min: 0.5, max: 30.0, description: "zero-force alignment on the face: give up after this long (the pad levels at 5-10 deg/s: a face 35 deg off the approach takes 5-7 s)"}
  clearance_m: {type: float, unit: m, default: 0.01, min: 0.003, max: 0.05, description: "stand-off between touches"}
  tilt_deg: {type: float, unit: deg, default: 0.0, min: -45, max: 45, description: "pitch of the pad across the edge (the tracking skill's start)"}
  across_deg: {type: float, unit: deg, default: 25.0, min: 0, max: 80, description: "the pad normal turned over the edge from the face's normal"}
  miss_depth_m: {type: float, unit: m, default: 0.006, min: 0.001, max: 0.05, description: "a scan touch that finds nothing this far past the face's plane is a miss; keep it below the sensor housing's stand-off behind the pad surface (12 mm on the shipped arms): the housing is wider than the pad and, past the face's border, still above the face"}
  max_touches: {type: int, default: 40, min: 2, max: 500, description: "give up after this many touches of the scan"}
vars:
  touch_travel_m: 0.3
  touches: 0
  reconfigs: 0
  sidesteps: 0
  turns: 0
  entries: 0
  levels: 0
outputs: [contacts, edge_prior]
states:
  enter:
    do:
      - enter_region: {clearance_m: $2 * clearance_m, speed_m_s: 0.05, angular_speed_deg_s: 30.0}
    transitions:
      - {when: failed, goto: failure}
      - {goto: touch}
  touch:
    do:
      # compliant (impedance): the sensor housing, wider than the pad, meeting a ridge beside
      # it is pressed by a spring of a few N, not driven into by the servo's effort
      - guarded_move: {max_travel_m: $touch_travel_m, speed_m_s: 0.025, compliant: true}
      - {press_to_force: {force_n: $force_n}, if: found}
      - {record_contact: {edge: false, settle_frames: 3}, if: found}
      # a face sloping steeply across the pad (the contact force leaning 30 deg or more across
      # it) meets the sensor housing beyond 39 deg as the pad levels; a quarter turn round, the
      # pad touches again and levels end-on
      - {turn_pad: {}, if: "found and turns < 1 and not (contact and contact.type == 'edge')"}
      # level the pad on a face (a flush or a blind, pitched touch); a line under the pad
      # (an edge, a bar) is no face to level on
      # levelled to 0.01 N m about the pad centre (a 3 mm CoP at the 3 N touch, about 0.3 deg of
      # the pad on its foam), clear of the F/T torque noise (0.004 N m a sample, about 0.002
      # after the median filter, more with the arm's jitter): at 0.004 a pad flush on the face
      # (the tactile image a centred surface) did not settle on the Panda in 10 s
      - {zero_force_align: {force_n: $force_n, max_time_s: $align_time_s, torque_tol_nm: 0.01}, if: "found and not (contact and contact.type == 'edge') and 'turned' not in events"}
      - {record_contact: {edge: false, settle_frames: 3}, if: "found and not (contact and contact.type == 'edge') and 'align_blocked' not in events and 'turned' not in events"}
      - {scan_update: {}, if: "'align_blocked' not in events and 'turned' not in events"}
    set:
      turns: "turns + 1 if 'turned' in events else turns"
    transitions:
      - {when: failed, goto: failure}
      - {when: "'turned' in events", goto: touch}
      - {when: "'blocked' in events and sidesteps < 2", goto: sidestep}
      - {when: "'blocked' in events", goto: failure, reason: "the touch was blocked outside the pad again after stepping aside (the sensor housing or a link on the object: values.blocked)"}
      - {when: "'align_blocked' in events and reconfigs < 1", goto: reconfigure}
      - {when: "'align_blocked' in events", goto: failure, reason: "the arm cannot level the pad on the face it touched (a joint limit or a singularity on the way: values.align_blocked)"}
      - {when: "'retouch' in events", goto: retouch}
      - {when: "not found", goto: failure, reason: "nothing in the region along the approach direction"}
      - {when: "'unconfirmed' in events and levels < 1", goto: level}
      - {when: "'unconfirmed' in events", goto: failure, reason: "the imprint edges the touches showed moved with the pad (the pad pressed the face without lying flush on it): no face border confirmed"}
      - {when: "'edge_seen' in events", goto: place}
      - {when: "'face' in events or 'recentre' in events or 'confirm' in events", goto: scan}
      - {goto: failure, reason: "the first touch and the touches beside it are no flush face (a line, a point or not localised): the pad came down on edges or corners"}
  sidestep:
    # the sensor housing met the object beside the pad: its face is under the housing's
    # overhang, on the side the push came from; back the way the touch came, step that way
    do:
      - sidestep: {}
    set:
      sidesteps: "sidesteps + 1"
    transitions:
      - {when: failed, goto: failure}
      - {goto: touch}
  reconfigure:
    # levelling the pad met a joint limit or a singularity: the same pad pose with the arm in another configuration that leaves
    # room to level it, then touch again; where there is none, the face is one the arm only
    # just reaches flush (it faces away from the arm): enter again along the next approach
    do:
      - depart: {distance_m: $clearance_m}
      - reconfigure: {required: false}
    set:
      reconfigs: "reconfigs + 1"
    transitions:
      - {when: failed, goto: failure}
      - {when: "'reconfigured' in events", goto: touch}
      - {when: "approach_auto and entries < 2", goto: reenter}
      - {goto: failure, reason: "the arm cannot level the pad on the face it touched, in any configuration (a joint limit or a singularity: values.no_configuration)"}
  reenter:
    # the approach after the last one tried (approach_auto's: down and away from the robot
    # at 45 deg, then level away from it): another face, one the arm faces
    do:
      - enter_region: {clearance_m: $2 * clearance_m, speed_m_s: 0.05, angular_speed_deg_s: 30.0, skip_approaches: $entries + 1}
    set:
      entries: "entries + 1"
      reconfigs: 0
      sidesteps: 0
      turns: 0
    transitions:
      - {when: failed, goto: failure}
      - {goto: touch}
  retouch:
    # the first touch came down on an edge or a corner: touch again beside it, as entered
    do:
      - depart: {distance_m: $clearance_m}
      - scan_step: {step_m: $step_m, toward: $toward}
    transitions:
      - {when: failed, goto: failure}
      - {goto: touch}
  scan:
    do:
      - depart: {distance_m: $clearance_m}
      - scan_step: {step_m: $step_m, toward: $toward}
      - {guarded_move: {max_travel_m: $clearance_m + miss_depth_m, speed_m_s: 0.02}, if: "'left_region' not in events"}
      - {press_to_force: {force_n: $force_n}, if: "found and 'left_region' not in events"}
      - {record_contact: {edge: false, settle_frames: 3}, if: "found and 'left_region' not in events"}
      - {scan_update: {}, if: "'left_region' not in events"}
    set:
      touches: "touches + 1"
    transitions:
      - {when: failed, goto: failure}
      - {when: "'left_region' in events", goto: failure, reason: "no edge within the region: the face went on to the region's border"}
      - {when: "'unconfirmed' in events and levels < 1", goto: level}
      - {when: "'unconfirmed' in events", goto: failure, reason: "the imprint edges the touches showed moved with the pad (the pad pressed the face without lying flush on it): no face border confirmed"}
      - {when: "'edge_seen' in events or 'bracketed' in events", goto: place}
      # a touch re-centred or confirming before any flush face came down on an edge or a
      # corner again: touch beside it, as from the first touch
      - {when: "'retouch' in events", goto: retouch}
      - {when: "touches >= max_touches", goto: failure, reason: "no edge after max_touches touches"}
      - {when: "'face' in events or 'miss' in events or 'confirm' in events", goto: scan}
      - {when: "'not_face' in events and touches == 1", goto: failure, reason: "the touch centred on the first imprint is no face, no edge and no strip"}
      - {goto: failure, reason: "a scan touch was neither the face nor a miss (a line or a point imprint): something else is on the face"}
  level:
    # the imprint edges the touches showed moved with the pad (a first touch that came down
    # beside the face's border, re-centred and never levelled: the pad pressing the face at
    # a slant): level it where it presses, and look at the imprint again, afresh
    do:
      - zero_force_align: {force_n: $force_n, max_time_s: $align_time_s, torque_tol_nm: 0.01}
      - {record_contact: {edge: false, settle_frames: 3}, if: "'align_blocked' not in events"}
      - {scan_update: {fresh_candidates: true}, if: "'align_blocked' not in events"}
    set:
      levels: "levels + 1"
    transitions:
      - {when: failed, goto: failure}
      - {when: "'align_blocked' in events and reconfigs < 1", goto: reconfigure}
      - {when: "'align_blocked' in events", goto: failure, reason: "the arm cannot level the pad on the face it touched (a joint limit or a singularity on the way: values.align_blocked)"}
      - {when: "'unconfirmed' in events", goto: failure, reason: "the imprint edges the touches showed moved with the pad, also levelled on the face: no face border confirmed"}
      - {when: "'edge_seen' in events or 'bracketed' in events", goto: place}
      - {when: "'retouch' in events", goto: retouch}
      - {when: "'face' in events or 'miss' in events or 'confirm' in events or 'recentre' in events", goto: scan}
      - {goto: failure, reason: "the touch levelled on the face is no flush face (a line or a point imprint)"}
  place:
    do:
      - depart: {distance_m: $clearance_m}
      - place_across_edge: {tilt_deg: $tilt_deg, across_deg: $across_deg, clearance_m: $1.2 * clearance_m}
    transitions:
      - {when: failed, goto: failure}
      - {goto: success}
