# neckid's recommended model for the real spring neck, chosen by held-out numbers
# (neckid/report/realdata.py; tests/report/test_real_data_comparison.py): trained on
# one payload's HumaSoft recording, tested on the other (all rows), motor-angle RMSE:
#   candidate                         0 g -> 1000 g   1000 g -> 0 g   (seeds 0 / 1)
#   (64, 64) tanh, sin/cos  (this)     7.47 / 7.24     8.88 / 9.03
#   constant 10x25 tanh, raw           6.42 / 7.38     9.73 / 9.16
#   constant 10x25 elu, sin/cos        8.66 / 6.85     9.67 / 8.79
#   hybrid (configs/train/neckid-hybrid.yaml)  12.24   10.12
#   calibrated analytical              11.93          11.10
#   analytical CC (nominal)            12.25          14.35
# The hybrid is best WITHIN a recording (grouped val RMSE about 3 deg) but across
# payloads the networks do better: the payload moves the poses outside the training
# range and a saturating network maps them near the largest motor angles it has
# seen, which is where the other payload needs them. No payload input: with one
# payload in the training data it cannot be learned. Lowest spread over seeds and
# directions of the candidates; sin/cos respects 0 = 360 deg.
# Re-checked by leave-one-payload-out over the real spring recordings, one model per
# recording kind, the two disagreeing closed-loop sessions left out (neckid evaluate-real
# --preset readme; README "On the real necks"; 3 seeds): this model 1.18 +- 0.15 deg on
# the inner payloads (0.2..0.8 kg), 8.90 deg at 0 / 1 kg. For the real neck the table's
# lowest of neckid's candidates is the same network on the tilt vector
# (configs/train/neckid-best-tilt.yaml, 1.10 +- 0.02 / 10.35 deg); this file is kept
# unchanged as the virtual-neck demo's model. A payload input does not pay on these data
# (configs/train/neckid-best-payload.yaml: 2.15 deg inside).
name: neckid-best
description: "MLP (64,64) tanh, sin/cos orientation, standardised, 100 epochs"
backend: torch
model: {kind: mlp, direction: inverse, hidden: [64, 64], activation: tanh,
        inputs: [inclination_deg, orientation_deg], orientation_encoding: sincos}
trainer: {optimizer: adam, learning_rate: 0.001, lr_schedule: constant, weight_decay: 0.0001,
          epochs: 100, batch_size: 200, seed: 0, checkpoint_every: 10}
