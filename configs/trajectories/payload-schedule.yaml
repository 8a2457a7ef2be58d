# A payload schedule: a small ring of poses repeated for payloads 0..1 kg in
# steps of 0.2 kg (the group's payload tests, data/humasoft). The payload changes
# by hand between repetitions on the real neck; the virtual neck sets it.
description: Eight poses at 20 deg, repeated for 0..1 kg in steps of 0.2 kg.
kind: grid
inclination_deg: [20]
orientation_deg: {start: 0, stop: 315, step: 45}
dwell_s: 2.0
sample_rate_hz: 50
payload_schedule_kg: {start: 0.0, stop: 1.0, step: 0.2}
