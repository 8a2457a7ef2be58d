# The 8-level variant of the Section 5.3 grid that gives the 28,800 points the
# thesis states: inclination 5..40 deg in steps of 5, 36 orientations, 100
# samples per pose: 288 poses x 100 = 28,800.
description: Thesis grid with 8 inclination levels, 28,800 samples (Section 5.3).
kind: grid
inclination_deg: {start: 5, stop: 40, step: 5}
orientation_deg: {start: 0, stop: 350, step: 10}
dwell_s: 2.0
sample_rate_hz: 50
payload_kg: 0.0
