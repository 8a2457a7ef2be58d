# Data-collection grid of thesis Section 5.3: inclination
# 5..35 deg in steps of 5 (7 levels), orientation 0..350 deg in steps of 10 (36),
# 2 s per pose at 50 Hz = 100 samples: 252 poses, 25,200 samples.
# The thesis states 28,800 points, which needs 8 levels: see thesis-grid-8.yaml.
description: Thesis data-collection grid, 7 inclination levels (Section 5.3).
kind: grid
inclination_deg: {start: 5, stop: 35, step: 5}
orientation_deg: {start: 0, stop: 350, step: 10}
dwell_s: 2.0          # the IMU needs about 2 s to settle (Figure 5.4)
sample_rate_hz: 50    # 100 samples in 2 s
payload_kg: 0.0
