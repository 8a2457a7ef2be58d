# Thesis Table 5.2 (Section 5.4.2): the selected network, constant family,
# 10 hidden layers of 25, TANH, 100 epochs. Thesis way: raw degrees in, no payload.
name: thesis-table-5-2-constant-tanh
description: "Table 5.2: constant 10 x 25, TANH, 100 epochs"
backend: torch
model: {kind: mlp, direction: inverse, family: constant, depth: 10, activation: tanh,
        inputs: [inclination_deg, orientation_deg], orientation_encoding: raw}
trainer: {optimizer: adam, learning_rate: 0.001, lr_schedule: constant, weight_decay: 0.0001,
          epochs: 100, batch_size: 200, seed: 0, checkpoint_every: 10}
