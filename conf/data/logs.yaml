# Imported driving logs (python -m neural_rmp.data.logs import LOG.h5 --out data/finetune):
# expert-labelled shards of recorded drives, for fine-tuning (experiment=finetune).
defaults:
  - cpu
  - _self_

name: logs
dir: data/finetune
source: logs                # never generated: import the logs first
loader:
  batch_size: 32
  num_workers: 1
  val_fraction: 0.2
  samples_per_epoch: null
