# @package _global_
# A few batches per epoch, two epochs.
trainer:
  max_epochs: 2
  limit_train_batches: 5
  limit_val_batches: 2
