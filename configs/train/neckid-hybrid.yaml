# A hybrid model for the real spring neck: the calibrated analytical
# CC model (least-squares geometry, orientation offset, common-mode motor offset)
# plus a small residual MLP on sin/cos orientation. On the HumaSoft recordings it is
# the best model within a recording (grouped val RMSE about 3 deg) but not across
# payloads (12.2 / 10.1 deg); see configs/train/neckid-best.yaml and
# neckid/report/realdata.py. Train it with `neckid train --config configs/train/neckid-hybrid.yaml`
# or neckid.report.realdata.fit_model_from_config. A hybrid has no MLP-only model keys
# (hidden, family, depth, activation): its network is model.residual, seeded by trainer.seed.
name: neckid-hybrid
description: "hybrid: calibrated CC + residual MLP (32,32) tanh, sincos orientation"
model:
  kind: hybrid
  direction: inverse
  base: {offsets: common}
  residual: {hidden: [32, 32], activation: tanh, orientation_encoding: sincos,
             payload_input: false, weight_decay: 0.001, learning_rate: 0.003,
             epochs: 300, batch_size: 256, patience: 30}
trainer: {seed: 0}
