# Thesis Table 5.1: the simple MLP, hidden (5, 5, 5), logistic, trained with
# scikit-learn's MLPRegressor defaults otherwise (adam, lr 0.001, alpha 0.0001,
# batch 200, max_iter 200 with its stop at tol 1e-4 over 10 epochs, no early
# stopping). Thesis way: the IMU's inclination and orientation in degrees in
# (raw, no payload), the encoders' motor angles in rad out (Section 5.3.2).
# Table 5.1 states the layers and the activation only and Figure 5.6 shows no
# number, so every other setting is MLPRegressor's default, as here.
#
# What it reaches on the demo's data (thesis-soft, the 7 x 36 grid of Section
# 5.3.1 through the CAN stack, 51 settled samples per pose, 176 training poses):
# a validation motor-angle RMSE of 11.9 deg for seed 0 and 11.9 to 18.6 deg over
# seeds 0-9 (mean 15.4), all 200 epochs run (the training loss still falls by
# more than tol). neckid standardises inputs and outputs before MLPRegressor;
# the thesis's other readings fit worse (seeds 0-4: unscaled 21 to 30 deg;
# min-max to [0, 1], the range Section 5.2 names for the logistic, collapses to
# the mean, 107 deg), so the units are not the cause. The thesis's own data
# treatment (all 100 samples per pose, 70/30 of the rows so that every pose is in
# training: 17,643 rows, twice the steps per epoch) gives 9.0 to 11.8 deg over
# seeds 0-9 (the validation rows then share poses with training), stopping at tol
# after 127 to 162 epochs. Either way the network cannot represent the map at the
# rim of the workspace nor across the raw orientation's seam at 0 = 360 deg. The
# demo's target at 32.4 deg / 298 deg stays out of reach unloaded for every seed:
# the closest the neck gets through the network is 8.0 to 11.2 deg away on the
# demo's data, 0.58 to 7.4 deg with the thesis's treatment (1 kg: 5.8 to 10.2 and
# 0.0 to 5.2 deg). Over the 252 grid targets the seed-0 network misses 80 by more
# than 0.5 deg unloaded (66 at 1 kg; up to 10.8 deg at 35 deg). The demo counts
# such targets as out of the model's reach (neckid/pipeline/study.py: reach).
name: thesis-simple-mlp
description: "Table 5.1: hidden (5,5,5), logistic (MLPRegressor defaults otherwise)"
backend: sklearn
model: {kind: mlp, direction: inverse, hidden: [5, 5, 5], activation: logistic,
        inputs: [inclination_deg, orientation_deg], orientation_encoding: raw}
trainer: {optimizer: adam, learning_rate: 0.001, lr_schedule: constant, weight_decay: 0.0001,
          epochs: 200, batch_size: 200, seed: 0, checkpoint_every: 10}
