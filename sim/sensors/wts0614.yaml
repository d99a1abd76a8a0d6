# Weiss Robotics WTS 0614 tactile sensor matrix on a compliant foam pad: the default preset.
# Units: metres, newtons, pascals, ADC counts. Model: sim/tactile_array.py.
kind: sensor
description: >-
  Weiss WTS 0614: 6 x 14 taxels at 3.4 mm on a foam pad (tactile only; pair it with
  ftc50_40 for the wrist F/T sensor). Foam stiffness and border tuned so the simulated
  critical angle at 8 N is the paper's 18 deg (bench/sensor.py).
tactile:
  name: wts0614
  rows: 6                       # 6 x 14 cells (seed 001, ch. 2; seed 004, sec. III)
  cols: 14                      # columns run along the pad's long side (x)
  pitch_m: 0.0034               # 3.4 mm cell pitch (seed 001, ch. 2; seed 004, sec. III)
  active_offset_m: [0.0, 0.0]   # active area centred on the pad
  border_m: [0.003, 0.003]      # blind pad border each side -> pad 53.6 x 26.4 mm; with the
                                # stiffness below gives the critical angle (platform notes)
  foam_thickness_m: 0.006       # deepest indentation the rays measure; must stay below the
                                # pad thickness of the robot file
  # Corner-spring stiffness of PyBullet's pad contact (a model knob, not a physical foam
  # stiffness: platform notes). Measured on the rig (bench/sensor.py, 8 N, 0.5 deg steps):
  # k = 2500 -> 25.0 deg (mu 0.5) / 21.0 deg (mu 0); 2800 -> 21.0 / 18.5; 3000 -> 19.0 / 17.0;
  # 3200 -> 17.5 / 16.0. Paper: 18 deg at 8 N (seed 003, 4.1).
  contact_stiffness_n_per_m: 3000.0
  contact_damping: 40.0         # keep <= 100: more makes a held force creep (platform notes)
  psf_sigma_m: 0.0015           # 2-D Gaussian point spread of the foam (seed 001, ch. 2 Fig. 2.15);
                                # sigma ~ 0.44 cell: an indentation also loads the neighbours
  noise_counts: 2.0             # additive Gaussian read-out noise, std in counts
  adc_bits: 12                  # 12-bit values (Weiss DSA-class read-out) -> 0..4095
  curve_pressure_pa: 60000.0    # c = 4095 (1 - exp(-p / 60 kPa)): 8 N flat ~ 370 counts,
                                # 8 N on a 20 mm sphere peaks ~ 2100 counts (no saturation)
  threshold_counts: 40          # ~590 Pa = 6.8 mN on one cell; 20 sigma above the noise
  frame_rate_hz: 250.0          # WTS 0614 streams up to ~270 frames/s; 250 Hz = every 4th 1 kHz step
