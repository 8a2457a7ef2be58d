# Section 6.4.1 (IMU-based control): inclination steps of 15 deg at orientations
# 0, 22.5, 45, 67.5 and 90 deg, back to rest after each step (the figures show the
# inclination returning to about 0 between steps), payloads 0..500 g in steps of
# 100 g. The dwell is not stated: 3 s per step and per rest.
description: Section 6.4.1, 15 deg steps at five orientations, 0..0.5 kg.
kind: steps
orientations_deg: [0, 22.5, 45, 67.5, 90]
inclinations_deg: [15]
rest_inclination_deg: 0
dwell_s: 3.0
sample_rate_hz: 100
payload_schedule_kg: {start: 0.0, stop: 0.5, step: 0.1}
