"""Plan texts shared by tests."""

#: a quick plan: one approach onto the default scene's box top (~2 s of simulated time)
TOUCH_PLAN = """\
kind: plan
name: touch_box_top
description: approach the box on the default scene from above and touch its top face
robot: iiwa
scene: default
seed: 3
limits: {max_sim_time_s: 20, force_limit_n: 20}
tree:
  sequence:
    memory: true
    children:
      - skill: approach
        params: {start_pose: {xyz: [0.55, 0.0, 0.29], rpy_deg: [180, 0, 90]}, direction: [0, 0, -1],
                 max_travel_m: 0.15, force_n: 3.0}
      - condition: "n_contacts >= 1"
"""
