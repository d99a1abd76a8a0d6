kind: plan
name: tap_the_box
description: >
  Uses a skill that is not in the built-in library (examples/skills/tap_twice.yaml, named
  under `skills:`): put the pad above the box of the default scene and tap its top twice.
robot: iiwa
scene: default
seed: 0
limits: {max_sim_time_s: 60, force_limit_n: 20}
skills: [../skills/tap_twice.yaml]
tree:
  sequence:
    memory: true
    children:
      - skill: tap_twice
        params: {point: [0.55, 0.0, 0.25], reach_m: 0.05, force_n: 4.0, taps: 2}
