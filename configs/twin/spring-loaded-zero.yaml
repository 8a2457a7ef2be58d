# The spring twin with its cables zeroed on the loaded neck (cables.zero_under_payload,
# neckid/twin/statics.py loaded_zero_slack_m): each recording session's motors zeroed with the
# head and payload mounted, the cables just taut on the straight neck, instead of zeroed on the
# unloaded neck as configs/twin/spring.yaml is. In spring.yaml the payload's weight compresses the
# spring (0.7 mm at 0 kg: the platform alone; 5.6 mm at 1 kg) and leaves every cable slack at
# motor angle 0 by that much (0.07 to 0.59 rad of winch), so that twin bends less with payload
# and folds at 1 kg, where the open-loop recordings bend as far at 1 kg as at 0 kg (IMU over
# commanded CC inclination 0.91 / 0.96 at 15 deg, 0 / 1 kg).
#
# Calibrated with neckid.twin.calibrate.fit_twin (bending_scale, winch_radius_scale; started from
# spring.yaml, max_nfev 20) on the same kinds of held poses as spring.yaml: spring-open-loop 0 g
# and 1000 g (18 evenly spaced poses each) + three-necks-step spring 0..1000 g, 42 poses, read
# through the importer (neckid.datasets.humasoft.import_humasoft, steady_states_from_frame).
# Nothing of spring-closed-loop enters. Inclination residual RMS 1.52 deg, max 5.15 deg (the 1 kg
# step, 25.0 deg on the IMU, twin 5.2 deg under); per file RMS: open loop 0.97 (0 g), 1.49
# (1000 g); steps 2.32 / 1.53 / 0.61 / 2.10 / 0.85 / 5.15 (0..1000 g). The same fit with the cables
# zeroed unloaded: RMS 3.78, max 8.03 deg. Freeing cable stiffness and payload COM height as well
# gave RMS 1.41 with the COM height at its bound and the stiffness at 3.3e3 N/m: not kept.
# The held poses cannot tell the cable stiffness above about 3000 N/m; the step ringing can, and
# prefers 3000 N/m (configs/twin/spring-loaded-zero-rocking.yaml, its header says why): this
# quasi-static file keeps spring.yaml's 9.7e4 N/m, the held poses' best fit.
# Under the recorded settled closed-loop commands read at 1 rad per unit, this twin (which never
# saw a closed-loop file) holds the 12 segments at 0.4..1 kg at 14.0..15.3 deg (recorded 15.0).
# Not yet run through `neckid settling` to the end: with its stiff taut cables the loop run took
# 110 s at 0 kg and over 35 min at 1 kg on a loaded 2-core machine (spring-loaded-zero-rocking.yaml
# at 3000 N/m: 75 to 115 s per payload).
neck: spring
rod:
  n_segments: 16
  bending_scale: 1.2835
  axial_scale: 1.0
cables:
  stiffness_n_m: 97000.0
  max_tension_n: 30.0     # the 10 mm winch with the drive's 0.28 N m holds 28 N
  pretension_m: 0.0
  zero_under_payload: true
loads:
  payload_com_height_m: 0.03
imperfections:
  winch_radius_scale: 0.9890
