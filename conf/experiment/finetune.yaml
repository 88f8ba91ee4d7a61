# @package _global_
# Fine-tune a trained checkpoint on imported logs (docs/reference.md, "Data, labels, networks and training": the authors fine-tune on
# 13k real hallway images labelled by the expert):
#   python train.py experiment=finetune init_from=runs/cpu_rmp/TIME/checkpoints/last.ckpt \
#       data.dir=data/finetune
defaults:
  - override /data: logs
  - override /dagger: "off"
name: finetune_${model.name}
init_from: ???
model:
  module:
    lr: 1.0e-4
trainer:
  max_epochs: 3
