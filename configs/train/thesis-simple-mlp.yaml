# Thesis Table 5.1: the simple MLP, hidden (5, 5, 5), logistic, trained with
# scikit-learn's MLPRegressor defaults otherwise (adam, lr 0.001, alpha 0.0001,
# batch 200, 200 epochs). Thesis way: raw degrees in, no payload.
name: thesis-simple-mlp
description: "Table 5.1: hidden (5,5,5), logistic (MLPRegressor defaults otherwise)"
backend: sklearn
model: {kind: mlp, direction: inverse, hidden: [5, 5, 5], activation: logistic,
        inputs: [inclination_deg, orientation_deg], orientation_encoding: raw}
trainer: {optimizer: adam, learning_rate: 0.001, lr_schedule: constant, weight_decay: 0.0001,
          epochs: 200, batch_size: 200, seed: 0, checkpoint_every: 10}
