# One GPU, mixed precision (the paper profile).
defaults:
  - default
  - _self_
accelerator: gpu
devices: 1
precision: 16-mixed
