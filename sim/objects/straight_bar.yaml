kind: object
name: straight_bar
description: >
  A straight flat metal bar standing on its narrow side, fixed at both ends
  (seed 001, 4.3.4-4.3.5: straight bar following). The pad follows its 6 mm top edge.
shape:
  type: bar
  section: [0.006, 0.03]     # width (local y), height (local z), metres
  length: 0.40               # along local x from the frame origin
mass_kg: 0.0
friction: 0.4
color: [0.6, 0.62, 0.66, 1.0]
