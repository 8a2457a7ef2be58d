# neckid's own MLP search: the Table 5.3 space plus sin/cos orientation, scored on
# folds of whole commanded poses (shuffled, seeded), so no pose straddles train
# and test and the score measures interpolation over the workspace.
name: neckid-mlp
description: "Table 5.3 space on grouped folds, sin/cos orientation"
engine: fast-mlp
estimator: {activation: logistic, random_state: 0, max_iter: 200}
inputs: [inclination_deg, orientation_deg]
orientation_encoding: sincos
grid:
  hidden_layer_sizes: [[10, 10], [50, 50, 50]]
  activation: [logistic, tanh]
  solver: [adam]
  alpha: [0.0001, 0.05]
cv: {strategy: group-shuffled, n_splits: 5, seed: 0}
rows: train
scoring: neg_mean_squared_error
runner: {backend: local, n_jobs: -1}
