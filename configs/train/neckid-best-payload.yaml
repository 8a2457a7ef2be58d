# A payload-aware variant of configs/train/neckid-best.yaml measured by
# leave-one-payload-out on the real spring recordings (neckid evaluate-real,
# neckid/report/realdata_lopo.py): the same (64, 64) tanh network with the payload
# as an input and the orientation as the tilt vector (alpha cos beta, alpha sin beta).
name: neckid-best-payload
description: "MLP (64,64) tanh, tilt-vector orientation, payload input, standardised, 100 epochs"
backend: torch
model: {kind: mlp, direction: inverse, hidden: [64, 64], activation: tanh,
        inputs: [inclination_deg, orientation_deg, payload_kg], orientation_encoding: tilt}
trainer: {optimizer: adam, learning_rate: 0.001, lr_schedule: constant, weight_decay: 0.0001,
          epochs: 100, batch_size: 200, seed: 0, checkpoint_every: 10}
