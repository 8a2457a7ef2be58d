# Virtual neck defaults for the thesis soft-link neck (configs/necks/thesis-soft.yaml).
# Keys not given take the built-in defaults of neckid/twin/config.py (documented there).
# Chosen so that, commanded by the constant-curvature IK, the twin shows what the thesis
# and data/humasoft show (data/humasoft/README.md):
# 20 deg / 90 deg lands at ~18.6 deg at 0 kg, ~0.85 deg higher at 1 kg (the soft 25 mm
# step files: +0.8 deg), small inclinations within 0.3 deg, the deviation growing with
# inclination (2.8 deg at 35 deg), orientation errors below 1 deg.
neck: thesis-soft
rod:
  n_segments: 16        # integration steps along the link (rod.py; CC-exact at any N)
  bending_scale: 0.5    # E I of the vertebra-shaped printed link / E I of the full 25 mm rod
  axial_scale: 1.0      # E A of the full section (axial compression is small for NinjaFlex)
  poisson_ratio: 0.45   # NinjaFlex, for the torsion rigidity G J
cables:
  stiffness_n_m: 5000.0 # effective stiffness of each cable path (cable stretch + sheath + winch)
  max_tension_n: 30.0   # refused past this; the drive holds 0.28 N m / 7.5 mm = 37 N at most
  play_m: 2.0e-4        # friction/hysteresis band of the cable path (simulator only)
  pretension_m: 1.0e-3  # cables shortened by 1 mm at motor angle 0 (assembly pretension)
loads:
  gravity_m_s2: 9.81
  platform_mass_kg: 0.05       # printed platform with the IMU board
  platform_com_height_m: 0.01
  payload_com_height_m: 0.05   # payload centre of mass above the platform
  payload_com_offset_m: [0.0, 0.0]
imperfections:
  anchor_offset_std_m: 3.0e-4  # anchor holes placed to +-0.3 mm (1 sigma) in their plane
  winch_radius_rel_std: 0.01   # 1 % per winch
  winch_radius_scale: 1.0      # the recordings' rig fits 1.29 (see calibrate.py); the preset's r is kept
drive:
  velocity_pole_rad_s: 54.89   # thesis Eq. 6.1
  encoder_lines: 512           # x 4 quadrature x 24:1 gear = 49152 counts per output turn
  gear_ratio: 24.0
  profile_velocity_rad_s: 10.0
  profile_acceleration_rad_s2: 60.0
  current_limit_a: 2.0
imu:
  rate_hz: 100.0
  filter_time_constant_s: 0.5  # settles in ~2 s (thesis Figure 5.4)
  noise_std_deg: 0.025         # data/humasoft/mocap-vs-imu (fit_imu_error)
  scale: [0.95, 0.98]          # roll, pitch gain against mocap
  bias_deg: [-0.9, -2.0]       # roll, pitch bias against mocap
  mount_offset_deg: [0.0, 0.0]
simulation:
  dt_s: 0.001                  # drives at 1 kHz
  statics_rate_hz: 100.0       # quasi-static neck re-solved at 100 Hz while moving
