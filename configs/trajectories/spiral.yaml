# A spiral: the inclination rises from 2 to 38 deg while the orientation turns
# five times, 180 poses, 0.5 s each (a slow continuous sweep of the workspace).
description: Spiral sweep, 2..38 deg over five turns.
kind: spiral
n_poses: 180
inclination_deg: {min: 2, max: 38}
turns: 5
dwell_s: 0.5
sample_rate_hz: 50
payload_kg: 0.0
