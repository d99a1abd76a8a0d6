# SCHUNK FTC 50-40 six-axis wrist force-torque sensor (seed 003, 3.2). Force-torque only.
# Units: newtons, newton-metres, metres, kilograms, hertz.
kind: sensor
description: >-
  SCHUNK FTC 50-40: +-150 N, +-4 Nm (Mx, My), +-8 Nm (Mz), 5 % accuracy, sampled every 1 ms
  (seed 003, 3.2). The haptic layer filters it with a median of 7 samples (seed 003, 3.2).
force_torque:
  name: ftc50_40
  force_range_n: [150.0, 150.0, 150.0]   # "a range of 150N for the forces" (seed 003, 3.2)
  torque_range_nm: [4.0, 4.0, 8.0]       # "4Nm for the torques Mx and My, and 8Nm for Mz"
  # "The accuracy is 5%", taken as 3 sigma = 5 % of the paper's 8 N working force (specs.py).
  noise_force_n: 0.13
  noise_torque_nm: 0.004                 # same relative level on a ~0.1 Nm working torque (assumed)
  bias: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]   # ideal zero offset; a run may override it
  rate_hz: 1000.0                        # "The data is sampled every 1ms" (seed 003, 3.2)
  thickness_m: 0.03                      # flange-to-pad standoff of the sensor body (assumed); a
                                         # standoff keeps link 7 off the surface (platform notes)
  mass_kg: 0.1                           # sensor body (assumed)
