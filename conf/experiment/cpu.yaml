# @package _global_
# Trains a working agent on 2 CPU cores: experiment=cpu_e6's data, network and StepLR schedule
# (front + rear 64 x 64 views, 60,000 samples an epoch, DAgger from the second epoch) trained to
# a flat validation loss: 10 epochs instead of 6, so its first 6 epochs are cpu_e6's. The network
# is held in the channels-last layout; best.ckpt and last.ckpt are kept (every epoch's too with
# callbacks.epoch_checkpoints.every_n_epochs=1). 44-76 min per head on 2 cores before data
# generation, DAgger and the driving check ran over both cores (the validation loss falls under
# 1 % in the last epoch).
defaults:
  - cpu_e6
name: cpu_${model.name}
model:
  module:
    channels_last: true
trainer:
  max_epochs: 10
