# @package _global_
# The paper's scale (a GPU job): ResNet-50 at 224 x 224 on 60,000 expert trajectories, mixed
# precision, DAgger from the second epoch.
defaults:
  - override /data: paper
  - override /trainer: gpu
name: paper_${model.name}
model:
  net:
    backbone: resnet50
data:
  loader:
    batch_size: 64
    num_workers: 8
    samples_per_epoch: 2000000
trainer:
  max_epochs: 10
dagger:
  episodes_per_space: 100
  cars: 32
  max_steps: 2000
