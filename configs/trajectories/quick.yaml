# Six poses, 9 s of neck time: for demos, docs and tests.
description: Six poses, 1.5 s each (9 s), for demos and tests.
kind: poses
poses_deg:
  - [10, 0]
  - [20, 60]
  - [10, 120]
  - [20, 180]
  - [10, 240]
  - [20, 300]
dwell_s: 1.5
sample_rate_hz: 50
payload_kg: 0.0
