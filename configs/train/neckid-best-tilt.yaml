# neckid's recommended model for the real spring neck with a payload 0.2..1 kg: the
# (64, 64) tanh network of configs/train/neckid-best.yaml with the orientation as the
# tilt vector (alpha cos beta, alpha sin beta), smooth through zero inclination; no
# payload input. Chosen by leave-one-payload-out over the real spring recordings, one
# model per recording kind, the two disagreeing closed-loop sessions (0 g, 200 g) left
# out (neckid evaluate-real --preset readme; README "On the real necks"; 3 seeds):
#   motor-angle RMSE, inner payloads 1.10 +- 0.02 deg (neckid-best 1.18 +- 0.15, the
#   thesis constant 10x25 ELU 1.07 +- 0.08: a tie within seed spread), 0 / 1 kg 10.35 deg
#   (neckid-best 8.90); pose (tilt) error at 0 / 1 kg through the calibrated forward
#   model 1.32 deg (neckid-best 2.64).
name: neckid-best-tilt
description: "MLP (64,64) tanh, tilt-vector orientation, standardised, 100 epochs"
backend: torch
model: {kind: mlp, direction: inverse, hidden: [64, 64], activation: tanh,
        inputs: [inclination_deg, orientation_deg], orientation_encoding: tilt}
trainer: {optimizer: adam, learning_rate: 0.001, lr_schedule: constant, weight_decay: 0.0001,
          epochs: 100, batch_size: 200, seed: 0, checkpoint_every: 10}
