# @package _global_
# The main job's training run (python -m neural_rmp): the cpu profile's small CNN at 64 x 64 on
# the demo data, 4 short epochs with DAgger rounds in 5 train spaces; a few minutes per head on
# 2 cores. A demonstration of the pipeline, not a working agent (that is experiment=cpu).
defaults:
  - override /data: demo
name: demo_${model.name}
data:
  loader:
    batch_size: 64
    num_workers: 0           # in the training process: on 2 cores a worker process fights
                             # torch's two threads (benchmarks/train.py)
    samples_per_epoch: 12000
trainer:
  max_epochs: 4
callbacks:
  progress_bar:
    refresh_rate: 20
dagger:
  spaces: [home_01, home_04, office_01, office_03, hall_01]
  episodes_per_space: 4
  max_steps: 400
