# SCHUNK FTC 50-40 as the paper's rig measured it: the datasheet model of ftc50_40.yaml plus a
# slowly wandering zero (temperature, creep, hysteresis of earlier loads) that white noise and
# the median filter cannot remove. Units: newtons, newton-metres, metres, kilograms, hertz.
kind: sensor
description: >-
  SCHUNK FTC 50-40 with zero drift, calibrated on seed 003, 4.1: FTS-contacts on the pad border
  have a 6 mm RMS error on the real rig ("The measured mean square error is 0.6 cm"); the
  datasheet model (ftc50_40) gives 1.2 mm in the same experiment (explore bench contacts).
force_torque:
  name: ftc50_40_drift
  force_range_n: [150.0, 150.0, 150.0]
  torque_range_nm: [4.0, 4.0, 8.0]
  noise_force_n: 0.13
  noise_torque_nm: 0.004
  calibration_error_fs: 0.05
  # Torque zero drift: 1 sigma 0.02 Nm (0.5 % of the 4 Nm range, inside the datasheet's 5 %),
  # correlation time 2 s (about one press-depart cycle). Chosen so that `explore bench contacts`
  # (seeds 0 and 1, 5 N presses at the border references) gives an FTS RMS error of 5.2 and
  # 6.5 mm, the paper's 6 mm; 0.01 Nm gives 2.8-3.6 mm, 0.03 Nm 7.5-9.9 mm.
  drift_torque_nm: 0.02
  drift_time_s: 2.0
  bias: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
  rate_hz: 1000.0
  thickness_m: 0.03
  mass_kg: 0.1
