# @package _global_
# The cpu experiment trained until its validation loss flattens: 10 epochs instead of 6 (the
# StepLR schedule unchanged, so its first 6 epochs are experiment=cpu's), the network in the
# channels-last layout, every epoch's checkpoint kept. About an hour for the rmp head on 2
# cores (docs/results.md §6: the validation loss falls 0.8 % in the last epoch).
defaults:
  - cpu
name: cpu_long_${model.name}
model:
  module:
    channels_last: true
trainer:
  max_epochs: 10
callbacks:
  epoch_checkpoints:
    every_n_epochs: 1
