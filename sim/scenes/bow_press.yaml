kind: scene
description: >
  One object of the bag-of-words dataset (sim/bow_objects.py) on a table, turned 30 deg, for
  the plan name_by_pressing: the arm presses it from above at random points until the
  recognizer (trained on data/bow_sim) is confident.
table: {height: 0.10, size: [0.6, 0.8], xy: [0.6, 0.0]}
objects:
  - model: bow_cross
    on_table: {xy: [0.60, 0.00], yaw_deg: 30}
