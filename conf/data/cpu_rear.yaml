# The cpu data with a rear view beside the front one (data.camera.views=[front, rear], one
# 64 x 128 image): the same episodes and labels as data=cpu, the images of both views. What
# experiment=cpu trains on (docs/results.md, "The learned agents": the rear view removes the reversing collisions).
defaults:
  - cpu
  - _self_
name: cpu_rear
camera:
  views: [front, rear]
