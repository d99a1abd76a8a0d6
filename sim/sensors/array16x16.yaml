# A 16 x 16 tactile array like the one of seed 000 (Barry Wright Corporation Sensoflex).
# Units: metres, newtons, pascals, ADC counts. Model: sim/tactile_array.py.
kind: sensor
description: >-
  16 x 16 force-sensing array over about one square inch (seed 000: "a 16 x 16 grid of
  force measurements across about one square inch of the compliant sensor"), 8-bit values
  (seed 000, Fig. 3 shows raw values up to 224). Tactile only.
tactile:
  name: array16x16
  rows: 16
  cols: 16
  pitch_m: 0.0015875            # 25.4 mm / 16 cells (seed 000, "about one square inch")
  active_offset_m: [0.0, 0.0]
  border_m: [0.003, 0.003]      # same blind border as the WTS preset -> pad 31.4 x 31.4 mm
  foam_thickness_m: 0.006
  foam_stiffness_n_per_m: 12000.0  # same foam mechanics as wts0614.yaml
  foam_damping_n_s_per_m: 35.0
  foam_tilt_stiffness_nm_per_rad: [2.1, 8.6]
  foam_tilt_damping_nms_per_rad: [0.005, 0.016]
  contact_recess_m: 0.0013
  edge_radius_m: 0.0
  psf_sigma_m: 0.0015           # same foam as the WTS preset: ~1 cell at this pitch
  noise_counts: 1.0             # seed 000, Fig. 3: idle cells read 0..7
  adc_bits: 8                   # 0..255 (Fig. 3 values up to 224)
  curve_pressure_pa: 60000.0    # 8 N flat over the pad ~ 32 counts; a sharp edge ~ 100-200
  threshold_counts: 8           # ~1.9 kPa = 4.8 mN on one 2.5 mm^2 cell; 8 sigma above the noise
  frame_rate_hz: 100.0          # assumed; a 1980s scanned array was far slower, a modern one faster
