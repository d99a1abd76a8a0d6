kind: plan
name: name_by_pressing
description: >
  Name the object by pressing (seed 004): press the pad on the object at random points
  (palpate, 8 N, pad level) while the bag-of-words recognizer reads each touch's tactile
  frame, until one class has probability >= threshold. Needs the dataset of
  'explore dataset collect' in data/bow_sim (the recognizer is trained from it at the first
  touch). result.json's recognition holds the answer, its probability and the touches used.
robot: iiwa
scene: bow_press
seed: 0
limits: {max_sim_time_s: 400, force_limit_n: 20}
blackboard: {threshold: 0.95}
tree:
  retry:
    name: press until confident
    attempts: 40
    child:
      sequence:
        memory: true
        children:
          - behaviour: bow_next_press
            name: pick a point
            params: {centre: [0.60, 0.0, 0.108], half_extent_m: [0.015, 0.015]}   # the pad always overlaps the cross
          - parallel:
              name: press and read
              policy: success_on_one
              children:
                - skill: palpate
                  params_from: touch
                  params: {force_n: 8.0, offset_m: 0.02, depart_m: 0.01, lift_m: 0.0}
                - behaviour: bow_recognize
                  name: recognize
                  params: {dataset: data/bow_sim, dn: 8, sp: 3, k: 50}
          - condition: "bow_probability is not None and bow_probability >= threshold"
            name: confident?
