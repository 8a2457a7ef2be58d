# Virtual neck defaults for the spring-based neck (configs/necks/spring.yaml).
# Rigidities from the spring itself (thesis Eq. 3.4 with the coil radius D/2, Table 3.1:
# beta_0 = 0.0505 N m^2, k = 2000 N/m; see neckid/twin/statics.py); the platform mass
# m_0 = 0.1 kg comes from the neck preset. Keys not given take the built-in defaults.
# Calibrated with neckid.twin.calibrate.fit_twin on data/humasoft: spring-open-loop 0 g and
# 1000 g (every 4th pose) + three-necks-step spring 0..1000 g, 42 held poses: inclination
# residual RMS 3.98 deg (22.3 deg before), max 8.9 deg (the 1000 g open-loop poses, which the
# twin under-predicts by 5-9 deg). Fitted: bending_scale 1.45, stiffness 9.7e4 N/m,
# winch_radius_scale 0.95.
neck: spring
rod:
  n_segments: 16
  bending_scale: 1.45
  axial_scale: 1.0
cables:
  stiffness_n_m: 97000.0
  max_tension_n: 30.0     # the 10 mm winch with the drive's 0.28 N m holds 28 N
  pretension_m: 0.0      # the fit used no pretension
loads:
  payload_com_height_m: 0.03
imperfections:
  winch_radius_scale: 0.95
