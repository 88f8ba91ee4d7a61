# @package _global_
# One training and one validation batch, no checkpoints of value (Lightning's fast_dev_run).
trainer:
  fast_dev_run: true
dagger:
  enabled: false
