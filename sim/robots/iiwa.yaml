# KUKA LBR iiwa (pybullet_data) carrying a SCHUNK FTC 50-40-class F/T sensor and a Weiss
# WTS 0614 tactile pad on its flange — the default platform (seed 003, Fig. 3).
kind: robot
name: iiwa
description: KUKA LBR iiwa with wrist F/T sensor and WTS 0614 tactile pad
urdf: pybullet_data:kuka_iiwa/model.urdf
flange_link: lbr_iiwa_link_7
base: {xyz: [0, 0, 0], rpy_deg: [0, 0, 0]}
# pad facing down in front of the robot, about 0.55 m out and 0.35 m high
home_q_deg: [0, 45, 0, -75, 0, 60, 0]
pad:
  # link 7's mesh reaches 46 mm beyond its frame along z: mount on that face (the flange)
  mount: {xyz: [0, 0, 0.046], rpy_deg: [0, 0, 0]}
  thickness_m: 0.012   # backing + 6 mm foam
  mass_kg: 0.05
tactile: wts0614
force_torque: ftc50_40
# where the pad may go (robot base frame, m): the safety monitor stops the arm outside;
# the iiwa reaches ~1.2 m from its shoulder
workspace: {min_m: [-1.2, -1.2, 0.0], max_m: [1.2, 1.2, 1.5]}
