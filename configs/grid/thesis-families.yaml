# Thesis Section 5.4.2 (Figures 5.10, 5.11): 3 architecture families x depths
# 10/20/30 x TANH/ELU, 100 epochs each: 18 runs, on the dataset's own grouped
# 70/30 split (cv: split), as the thesis trained them. Table 5.2 picked the
# constant 10 x 25 nets (configs/train/thesis-table-5-2-constant-*.yaml).
# `neckid compare RUN --out DIR` plots the loss curves per family.
name: thesis-families
description: "Chapter 5 family study: symmetric/constant/alternating x 10/20/30 x tanh/elu, 100 epochs"
engine: train
base: configs/train/thesis-table-5-2-constant-tanh.yaml
grid:
  model.family: [symmetric, constant, alternating]
  model.depth: [10, 20, 30]
  model.activation: [tanh, elu]
  trainer.epochs: [100]
cv: {strategy: split}
scoring: neg_mean_squared_error
runner: {backend: local, n_jobs: -1}
