# Weiss Robotics WTS 0614 tactile sensor matrix on a compliant foam pad: the default preset.
# Units: metres, newtons, pascals, ADC counts. Model: sim/tactile_array.py.
kind: sensor
description: >-
  Weiss WTS 0614: 6 x 14 taxels at 3.4 mm on a foam pad (tactile only; pair it with
  ftc50_40 for the wrist F/T sensor). Foam recess and border tuned so the simulated
  critical angle at 8 N is the paper's 18 deg (bench/sensor.py).
tactile:
  name: wts0614
  rows: 6                       # 6 x 14 cells (seed 001, ch. 2; seed 004, sec. III)
  cols: 14                      # columns run along the pad's long side (x)
  pitch_m: 0.0034               # 3.4 mm cell pitch (seed 001, ch. 2; seed 004, sec. III)
  active_offset_m: [0.0, 0.0]   # active area centred on the pad
  border_m: [0.003, 0.003]      # blind pad border each side -> pad 53.6 x 26.4 mm; with the
                                # recess below gives the critical angle
  foam_thickness_m: 0.006       # deepest indentation the rays measure; must stay below the
                                # pad thickness of the robot file
  # Mechanics (sim/foam.py): a rigid backing on springs along the pad normal and against
  # its rocking. The springs are what the F/T sensor reads, so the force never jumps with
  # PyBullet's contact point count (docs/safety.md). 12 kN/m and the tilt springs are the old
  # corner-spring pad's (4 x 3000 N/m at the corners: 12000 (l/2)^2 about x and y).
  foam_stiffness_n_per_m: 12000.0
  foam_damping_n_s_per_m: 35.0  # ~0.7 of critical for the 50 g pad
  foam_tilt_stiffness_nm_per_rad: [2.1, 8.6]
  foam_tilt_damping_nms_per_rad: [0.005, 0.016]   # ~0.7 of critical
  # The backing's face lies this far behind the sensing surface: the critical angle. Measured
  # on the rig (bench/sensor.py, 8 N, 0.5 deg steps; the same with mu 0.5 and mu 0): recess
  # 1.2 mm -> 17.0 deg, 1.3 -> 18.0, 1.4 -> 19.5, 1.55 -> 21.0. Paper: 18 deg at 8 N (seed 003, 4.1).
  contact_recess_m: 0.0013
  edge_radius_m: 0.0            # a box backing (> 0: a hull with rounded edges, sim/foam.py)
  backing_cells: [1, 5]         # the box as 5 rows of 53.6 x 5.3 mm, each its own shape:
                                # PyBullet keeps 4 contact points per shape pair, and one box
                                # sank 1.3 mm into a triangle mesh between them (docs/safety.md);
                                # rows only, odd: no seam on the centre line or across the border
  psf_sigma_m: 0.0015           # 2-D Gaussian point spread of the foam (seed 001, ch. 2 Fig. 2.15);
                                # sigma ~ 0.44 cell: an indentation also loads the neighbours
  noise_counts: 2.0             # additive Gaussian read-out noise, std in counts
  adc_bits: 12                  # 12-bit values (Weiss DSA-class read-out) -> 0..4095
  curve_pressure_pa: 60000.0    # c = 4095 (1 - exp(-p / 60 kPa)): 8 N flat ~ 370 counts,
                                # 8 N on a 20 mm sphere peaks ~ 2100 counts (no saturation)
  threshold_counts: 40          # ~590 Pa = 6.8 mN on one cell; 20 sigma above the noise
  frame_rate_hz: 250.0          # WTS 0614 streams up to ~270 frames/s; 250 Hz = every 4th 1 kHz step
