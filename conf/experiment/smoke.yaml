# @package _global_
# The test suite's training run: tiny data, a narrow CNN, two short epochs with one DAgger round.
defaults:
  - override /data: tiny
name: smoke_${model.name}
model:
  net:
    widths: [8, 16, 32, 64, 128]
    image_features: 64
    encoder: 32
    hidden: 64
trainer:
  max_epochs: 2
  limit_train_batches: 4
  limit_val_batches: 2
  log_every_n_steps: 1
dagger:
  spaces: [home_01]
  episodes_per_space: 2
  cars: 2
  max_steps: 60
  min_steps: 5
callbacks:
  closed_loop:              # off in the tests' runs; callbacks.closed_loop.enabled=true: quick
    enabled: false
    spaces: [home_01]
    episodes_per_space: 2
    max_steps: 40
