# Section 6.4 (soft-link neck, encoder loop only): orientation 90 deg and
# inclination steps "of 10, 20 and 1 deg" as printed; the 1 deg step is kept as
# printed (Figure 6.9 shows near-zero inclinations, where the orientation is
# arbitrary). Payloads 0, 600 and 1000 g. The dwell is not stated: 3 s, as the
# group's step tests (data/humasoft/three-necks-step) hold a step 3 s.
description: Section 6.4, inclination steps at orientation 90 deg, 0/0.6/1 kg.
kind: steps
orientations_deg: [90]
inclinations_deg: [10, 20, 1]
dwell_s: 3.0
sample_rate_hz: 100
payload_schedule_kg: [0.0, 0.6, 1.0]
