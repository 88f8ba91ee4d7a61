# Distributed data parallel: 2 processes on the CPU by default (gloo); on GPUs:
#   trainer=ddp trainer.accelerator=gpu trainer.devices=4
defaults:
  - default
  - _self_
strategy: ddp
devices: 2
