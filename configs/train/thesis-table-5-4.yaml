# Thesis Table 5.4: the best of the Table 5.3 grid search (configs/grid/thesis-table-5-3.yaml):
# hidden (50, 50, 50), logistic, solver adam, alpha 0.0001, learning rate constant;
# MLPRegressor defaults otherwise (lr 0.001, batch 200, 200 epochs). Thesis way:
# raw degrees in, no payload.
name: thesis-table-5-4
description: "Table 5.4: (50,50,50), logistic, adam, alpha 0.0001, constant"
backend: sklearn
model: {kind: mlp, direction: inverse, hidden: [50, 50, 50], activation: logistic,
        inputs: [inclination_deg, orientation_deg], orientation_encoding: raw}
trainer: {optimizer: adam, learning_rate: 0.001, lr_schedule: constant, weight_decay: 0.0001,
          epochs: 200, batch_size: 200, seed: 0, checkpoint_every: 10}
