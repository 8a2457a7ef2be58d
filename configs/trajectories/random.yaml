# Poses drawn uniformly over the workspace's spherical cap (0..40 deg, the design
# range of thesis Section 3.1), reproducible from the seed.
description: 200 random poses, uniform over the 0..40 deg cap.
kind: random
n_poses: 200
inclination_deg: {min: 0, max: 40}
seed: 0
dwell_s: 2.0
sample_rate_hz: 50
payload_kg: 0.0
