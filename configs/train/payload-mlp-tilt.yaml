# A payload-aware inverse network for the spring neck: the pose and the payload in,
# motor angles out; the orientation enters as tilt (raw: degrees; sincos: (sin, cos);
# tilt: (alpha cos beta, alpha sin beta)). Scored by leave-one-payload-out over every
# real spring recording: neckid evaluate-real (neckid/report/realdata_lopo.py).
name: payload-mlp-tilt
description: "MLP (50,50,50) tanh, tilt orientation, payload input"
backend: torch
model: {kind: mlp, direction: inverse, hidden: [50, 50, 50], activation: tanh,
        inputs: [inclination_deg, orientation_deg, payload_kg], orientation_encoding: tilt}
trainer: {optimizer: adam, learning_rate: 0.001, lr_schedule: constant, weight_decay: 0.0001,
          epochs: 200, batch_size: 200, seed: 0}
