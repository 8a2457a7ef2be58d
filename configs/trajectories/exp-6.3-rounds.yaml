# Section 6.3 (spring neck): two rounds of 360 deg in steps of 10 deg, the first
# at 15 deg inclination and the second at 25 deg, 1 s per step, repeated with
# payloads of 0, 500 and 1000 g. The sample rate is the group's (100 Hz logs).
description: Section 6.3, two orientation rounds at 15 and 25 deg, 0/0.5/1 kg.
kind: grid
inclination_deg: [15, 25]
orientation_deg: {start: 0, stop: 350, step: 10}
dwell_s: 1.0
sample_rate_hz: 100
payload_schedule_kg: [0.0, 0.5, 1.0]
