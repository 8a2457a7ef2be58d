# Thesis Table 5.3 (Section 5.4.3): scikit-learn GridSearchCV over MLPRegressor.
# Thesis-faithful on purpose, including its pitfall: GridSearchCV's default cv is
# KFold(5) WITHOUT shuffling. On data stored pose by pose (inclination level by
# level) each fold holds out contiguous poses - whole inclination levels - so the
# "CV score" measures extrapolation to unseen inclinations, not interpolation.
# The results say so too (folds_note). neckid's own searches use grouped folds
# (configs/grid/neckid-mlp.yaml). Scoring is GridSearchCV's default for a
# regressor: R^2. Raw degrees in, as the thesis fed them; random_state fixed.
# Best in the thesis (Table 5.4): (50,50,50), logistic, adam, alpha 0.0001, constant.
name: thesis-table-5-3
description: "Table 5.3 grid: 5 architectures x sgd/adam x alpha x learning-rate schedule, logistic"
engine: fast-mlp            # MLPRegressor semantics, batched; same best config and score as sklearn-mlp
estimator: {activation: logistic, random_state: 0, max_iter: 200}
inputs: [inclination_deg, orientation_deg]
orientation_encoding: raw
grid:
  hidden_layer_sizes: [[5, 5], [10, 10], [100], [50, 50, 50], [50, 100, 50]]
  activation: [logistic]
  solver: [sgd, adam]
  alpha: [0.0001, 0.05]
  learning_rate: [constant, adaptive]
cv: {strategy: kfold, n_splits: 5}
rows: all
scoring: r2
refit: true
dtype: float32
runner: {backend: local, n_jobs: -1}
