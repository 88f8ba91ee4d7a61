# @package hydra.launcher
# Training sweeps on one machine: joblib with one job at a time (each training uses all cores).
defaults:
  - joblib

n_jobs: 1
