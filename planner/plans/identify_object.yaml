kind: plan
name: identify_object
description: >
  Identify the object on the table and its placement by touch (seed 000): touch, read the
  contact as a tactile feature (flush surface, edge, corner), prune the interpretations of
  the nine rec_* models by object and network consistency and free space, and choose the
  next touch where it is expected to eliminate the most interpretations; stop when one
  determined interpretation remains (success) or the touch budget is spent (failure).
  The scene holds the notch block on its side (profile plane = world x-z, the object's own
  axes rpy (-90, 0, 0)), so touches from above are side touches of its profile; the rigid
  pad touches straight down (flush on the top side or over one of its ends). The answer
  goes to result.json under "recognition".
robot: iiwa
scene: rec_lying
seed: 0
limits: {max_sim_time_s: 240, force_limit_n: 20}
tree:
  selector:
    name: identify
    memory: true
    children:
      - repeat:
          count: 100
          child:
            sequence:
              name: one touch
              memory: true
              children:
                - behaviour: next_touch
                  name: choose the next touch
                  params:
                    budget: 6
                    first_point: [0.555, 0.0, 0.25]
                    plane_rpy_deg: [-90, 0, 0]
                    max_tilt_deg: 0     # straight down: the rigid pad lies flush on the top side
                    force_n: 4.0
                # a touch that fails goes on to 'recognize' all the same; one the safety monitor
                # stopped (last_skill.failure "safety monitor: ...") is used neither as a
                # feature nor as free space (planner/recognition.py)
                - force_success:
                    child:
                      skill: palpate
                      name: touch
                      params_from: touch
                      params: {depart_m: 0.02, lift_m: 0.02, speed_m_s: 0.03}
                - behaviour: recognize
                  name: interpret the contacts
                  params:
                    plane_rpy_deg: [-90, 0, 0]
                    sigma_angle_deg: 2.0
                - condition: "recognized is None"
                  name: still ambiguous?
      - condition: "recognized is not None"
        name: recognized?
