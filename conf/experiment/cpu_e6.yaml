# @package _global_
# The 6-epoch cpu profile: the small CNN on the cpu data (about 2,000 expert trajectories) seen
# by a front and a rear 64 x 64 view (data=cpu_rear: one backbone shared over the views), 6
# epochs of 60,000 samples, DAgger from the second epoch; about 22 min per head on 2 cores. Its
# validation loss is still falling at epoch 6: experiment=cpu continues the same schedule to 10.
# The front camera alone: data=cpu (docs/results.md, "The learned agents"). The depth head
# predicts the full circle (the scan and the 25 rear beams its labelling expert casts): it sees
# behind, as the rear view and the other heads' labelling expert do.
defaults:
  - override /data: cpu_rear
name: cpu_e6_${model.name}
model:
  net:
    depth_sector: all        # model=depth trains the depth_all head; the others ignore it
data:
  loader:
    batch_size: 64
    num_workers: 0           # in the training process: on 2 cores a worker process fights
                             # torch's two threads (benchmarks/train.py)
    samples_per_epoch: 60000
trainer:
  max_epochs: 6
dagger:
  episodes_per_space: 4
