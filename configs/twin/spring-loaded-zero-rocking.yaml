# The spring twin with its cables zeroed on the loaded neck (cables.zero_under_payload,
# neckid/twin/statics.py loaded_zero_slack_m) and its head's rocking on (neckid/twin/dynamics.py):
# the neck of configs/twin/spring-loaded-zero.yaml with the cable path at 3000 N/m, plus the
# dynamics, IMU lag and drive profile refitted on the open-loop steps. Load it by path:
# `neckid settling --twin-config configs/twin/spring-loaded-zero-rocking.yaml`.
#
# Statics: neckid.twin.calibrate.fit_twin (bending_scale, winch_radius_scale; cable stiffness
# held at 3000 N/m; max_nfev 20) on spring-open-loop 0 g and 1000 g (18 evenly spaced poses
# each) + three-necks-step spring 0..1000 g, 42 held poses through the importer: inclination
# residual RMS 1.73 deg, max 4.35 deg (the 1 kg step, twin 4.4 deg under); per file RMS: open
# loop 1.58 (0 g), 1.70 (1000 g); steps 1.66 / 1.06 / 0.63 / 2.40 / 0.31 / 4.35 (0..1000 g).
# Nothing of spring-closed-loop enters. Why 3000 N/m and not spring.yaml's 9.7e4: the held poses
# cannot tell the cable stiffness above about 3000 N/m (RMS 1.52 at 9.7e4, 1.51 with it free),
# but with taut cables it sets the head's tilt stiffness, and the steps ring at 11.0 / 8.5 / 7.7 Hz
# (0.4 / 0.6 / 0.8 kg): at 9.7e4 N/m the tilt stiffness is 343-349 N m/rad and the rocking pivot
# that rings at those frequencies would lie 0.36-0.39 m below the platform of a 0.1 m neck; at
# 3000 N/m it is 3.9 / 11.2 / 11.0 N m/rad and the pivot 14 / 48 / 44 mm deep.
#
# Dynamics: neckid.twin.step_fit.fit_step_dynamics on data/humasoft/three-necks-step/
# test_spring_{0,200,400,600,800}gr.csv, started from these statics (quasi-static, IMU 0.5 s,
# drive 10 rad/s): pivot_depth_m 0.0439 (median of the three above), damping ratio 0.0143
# (envelope decay 0.030 / 0.014 / 0.014), drive profile 34.5 rad/s and 3.55e4 rad/s^2, IMU filter
# 0.093 s. Normalised step-response RMS (IMU and encoder 1, first 2 s) 0.312 before, 0.133 after;
# IMU part per file 4.99 / 6.44 / 8.01 / 7.68 / 8.80 deg before -> 2.48 / 2.64 / 3.21 / 3.47 /
# 4.09 deg after (0 / 200 / 400 / 600 / 800 g); spring-rocking.yaml: 2.4 / 2.6 / 3.8 / 3.6 / 4.4.
# The 1 kg step no longer sits at the fold: tilt stiffness there 10.8 N m/rad.
neck: spring
rod:
  n_segments: 16
  bending_scale: 1.3452
  axial_scale: 1.0
cables:
  stiffness_n_m: 3000.0
  max_tension_n: 30.0     # the 10 mm winch with the drive's 0.28 N m holds 28 N
  pretension_m: 0.0
  zero_under_payload: true
loads:
  payload_com_height_m: 0.03
imperfections:
  winch_radius_scale: 1.0216
drive:
  profile_velocity_rad_s: 34.54
  profile_acceleration_rad_s2: 35507.0
imu:
  filter_time_constant_s: 0.093
dynamics:
  enabled: true
  damping_ratio: 0.0143
  pivot_depth_m: 0.0439
