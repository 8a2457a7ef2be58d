# A payload-conditioned hybrid for the spring neck: the calibrated analytical CC
# model plus a residual MLP that sees the payload (tilt-vector orientation). Scored
# by leave-one-payload-out over every real spring recording: neckid evaluate-real
# (neckid/report/realdata_lopo.py).
name: neckid-hybrid-payload
description: "hybrid: calibrated CC + residual MLP (32,32) tanh, tilt orientation, payload input"
model:
  kind: hybrid
  direction: inverse
  base: {offsets: common}
  residual: {hidden: [32, 32], activation: tanh, orientation_encoding: tilt,
             payload_input: true, weight_decay: 0.001, learning_rate: 0.003,
             epochs: 300, batch_size: 256, patience: 30}
trainer: {seed: 0}
