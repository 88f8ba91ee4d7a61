# @package _global_
# Overfit a handful of batches (the loss must go to ~0), no augmentation, no DAgger.
trainer:
  max_epochs: 20
  overfit_batches: 3
data:
  augment:
    enabled: false
dagger:
  enabled: false
