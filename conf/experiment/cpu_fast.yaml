# @package _global_
# experiment=cpu_onecycle with the precision chosen per host: model.module.precision=auto (a
# start-up probe times fp32 and bf16 autocast on this network and batch and trains in the
# faster) and the one-cycle peak halved to 5e-4, the peak bf16 trains stably at (at 1e-3 a
# bf16 run's validation loss rose to 55 at the peak and ended at 20.5 against fp32's 12.9; at
# 5e-4, 13.8). docs/results.md, "Training speed": the chain from a fresh clone to a holdout
# number and the bf16 / fp32 comparison over seeds.
defaults:
  - cpu_onecycle
name: cpu_fast_${model.name}
model:
  module:
    precision: auto
    lr: 5.0e-4
