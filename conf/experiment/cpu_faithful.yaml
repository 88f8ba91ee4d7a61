# @package _global_
# The paper-faithful form of the cpu experiment: experiment=cpu_e6's schedule and network (the
# 6-epoch schedule its Table-1 row was trained on), with what the authors did where the cpu
# profile differs: the rmp head regresses the log-form of the metrics (their released network;
# model.net.metric=log, ignored by the other heads) and the images are randomised by lighting
# only (data.looks=1, its own data directory). One front camera and the full per-point RMPs as
# the head's target, as in the paper.
defaults:
  - cpu_e6
name: cpu_faithful_${model.name}
model:
  net:
    metric: log
    depth_sector: laser      # model=depth is the paper's depth head: the 240-degree scan
data:
  looks: 1
  dir: data/cpu_looks1
  camera:
    views: [front]
