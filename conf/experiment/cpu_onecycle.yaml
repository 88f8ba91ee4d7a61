# @package _global_
# experiment=cpu in half the epochs: the same data, network and DAgger rule, 5 epochs with a
# one-cycle learning rate (per step up to a peak of 1e-3 over the first 30 % of the steps, then
# down to 1e-7) instead of StepLR's 3e-4 × 0.7 per epoch over 10 (docs/results.md,
# "Training speed": the schedule measured on the validation protocol).
defaults:
  - cpu
name: cpu_onecycle_${model.name}
model:
  module:
    schedule: onecycle
    lr: 1.0e-3
    warmup: 0.3
trainer:
  max_epochs: 5
