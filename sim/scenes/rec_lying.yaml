kind: scene
description: >
  A recognition object (rec_notch) held on its side above the table, its profile plane
  vertical (the world x-z plane, the object's axes rpy (-90, 0, 0): model x -> world x,
  model y -> world -z): its 120 mm planar side 0 faces up at z = 0.25 m (x from 0.49 to
  0.61 m, y from -0.03 to 0.03 m), so a downward palpation is a side touch of the profile
  (plan identify_object, tests of feature_from_contact).
table: {height: 0.10, size: [0.6, 0.8], xy: [0.6, 0.0], friction: 0.5}
objects:
  - model: rec_notch
    pose: {xyz: [0.55, 0.0, 0.205], rpy_deg: [-90, 0, 0]}
robot_base: {xyz: [0.0, 0.0, 0.0], rpy_deg: [0.0, 0.0, 0.0]}
