# A payload-aware inverse network for the spring neck: the pose and the payload in,
# motor angles out; the orientation enters as sincos (raw: degrees; sincos: (sin, cos);
# tilt: (alpha cos beta, alpha sin beta)). Scored by leave-one-payload-out over every
# real spring recording: neckid evaluate-real (neckid/report/realdata_lopo.py).
name: payload-mlp-sincos
description: "MLP (50,50,50) tanh, sincos orientation, payload input"
backend: torch
model: {kind: mlp, direction: inverse, hidden: [50, 50, 50], activation: tanh,
        inputs: [inclination_deg, orientation_deg, payload_kg], orientation_encoding: sincos}
trainer: {optimizer: adam, learning_rate: 0.001, lr_schedule: constant, weight_decay: 0.0001,
          epochs: 200, batch_size: 200, seed: 0}
