# Franka Emika Panda (pybullet_data): the hand and fingers below the flange are replaced by
# the F/T sensor and the tactile pad. No code change is needed for another arm: only this file.
kind: robot
name: panda
description: Franka Panda with wrist F/T sensor and WTS 0614 tactile pad instead of the hand
urdf: pybullet_data:franka_panda/panda.urdf
flange_link: panda_link8
base: {xyz: [0, 0, 0], rpy_deg: [0, 0, 0]}
# pad facing down 0.5 m out and 0.45 m high, above the objects of every shipped scene (the
# arm must start clear of them: SimRobot checks)
home_q_deg: [0, -10, 0, -120, 0, 110, 45]
pad:
  mount: {xyz: [0, 0, 0], rpy_deg: [0, 0, 0]}
  thickness_m: 0.012
  mass_kg: 0.05
tactile: wts0614
force_torque: ftc50_40
# where the pad may go (robot base frame, m): the Panda reaches ~0.86 m
workspace: {min_m: [-0.9, -0.9, 0.0], max_m: [0.9, 0.9, 1.2]}
