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
  # The same 5 % read as the accuracy class of the calibration: gain and cross-talk errors of
  # up to 5 % of full scale at a full-scale load (3 sigma per matrix entry), drawn once per
  # sensor instance; at the 8 N working load that is a fixed few-mNm torque error (ft_sensor.py).
  calibration_error_fs: 0.05
  bias: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]   # ideal zero offset; a run may override it
  rate_hz: 1000.0                        # "The data is sampled every 1ms" (seed 003, 3.2)
  thickness_m: 0.03                      # flange-to-pad standoff of the sensor body (assumed); a
                                         # standoff keeps link 7 off the surface (platform notes)
  mass_kg: 0.1                           # sensor body (assumed)
