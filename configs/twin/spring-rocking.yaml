# The spring twin with its head's rocking on (neckid/twin/dynamics.py): configs/twin/spring.yaml
# (the quasi-static spring twin, which the datasets, the transfer study and `neckid settling`
# use by default) plus the dynamics, IMU lag and drive profile fitted on the open-loop steps
# below. Load it by path: `neckid settling --twin-config configs/twin/spring-rocking.yaml`.
# Under the group's closed loop (thesis gains, 20 ms) this twin oscillates from 0.2 kg on, so
# that run takes far longer than the quasi-static one (neckid/report/settling.py).
#
# Virtual neck defaults for the spring-based neck (configs/necks/spring.yaml).
# Rigidities from the spring itself (thesis Eq. 3.4 with the coil radius D/2, Table 3.1:
# beta_0 = 0.0505 N m^2, k = 2000 N/m; see neckid/twin/statics.py); the platform mass
# m_0 = 0.1 kg comes from the neck preset. Keys not given take the built-in defaults.
# Calibrated with neckid.twin.calibrate.fit_twin on data/humasoft: spring-open-loop 0 g and
# 1000 g (every 4th pose) + three-necks-step spring 0..1000 g, 42 held poses: inclination
# residual RMS 3.98 deg (22.3 deg before), max 8.9 deg (the 1000 g open-loop poses, which the
# twin under-predicts by 5-9 deg). Fitted: bending_scale 1.45, stiffness 9.7e4 N/m,
# winch_radius_scale 0.95.
#
# Dynamics, IMU lag and drive speed: neckid.twin.step_fit.fit_step_dynamics on the open-loop
# steps data/humasoft/three-necks-step/test_spring_{0,200,400,600,800}gr.csv (command:
# python -m neckid.twin.step_fit <those files>). The 1000 g step is left out: there the
# twin's statics hold the head with all three cables slack (K = 0.04 N m/rad, near the
# fold), so its rocking would be 0.9 Hz where the recording rings at 6.35 Hz.
# * ringing of the recorded IMU: 11.01 / 8.47 / 7.74 Hz at 0.4 / 0.6 / 0.8 kg; with the
#   statics' tilt stiffness there (5.74 / 5.57 / 5.41 N m/rad) sqrt(K / I) matches them for
#   a rocking pivot 22.3 / 25.4 / 22.2 mm below the platform: pivot_depth_m 0.0223 (median;
#   one depth fits all three payloads);
# * envelope decay of that ringing: damping ratio 0.030 / 0.014 / 0.014: 0.0143 (median);
# * drives (least squares on encoder 1): profile velocity 34.5 rad/s, acceleration
#   3.55e4 rad/s^2 (the recorded encoders reach 90 % of a 1.9 rad step in 0.04-0.09 s);
# * IMU filter (least squares on the IMU, the rest held): 0.10 s.
# Normalised step-response RMS (IMU and encoder 1, first 2 s) 0.322 before (quasi-static,
# IMU 0.5 s, drive 10 rad/s), 0.140 after; IMU part per file 5.1 / 6.6 / 8.2 / 8.0 / 9.3 deg
# before -> 2.4 / 2.6 / 3.8 / 3.6 / 4.4 deg after (0 / 200 / 400 / 600 / 800 g).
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
drive:
  profile_velocity_rad_s: 34.5
  profile_acceleration_rad_s2: 35500.0
imu:
  filter_time_constant_s: 0.10
dynamics:
  enabled: true
  damping_ratio: 0.0143
  pivot_depth_m: 0.0223
