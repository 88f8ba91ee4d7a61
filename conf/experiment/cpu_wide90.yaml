# @package _global_
# experiment=cpu_onecycle on a wider world at the same frame budget: 90 training spaces
# (spaces=train_wide_90: the 15 train spaces, 75 new ones of all six building styles, a third of
# those as SLAM-style maps at 0.05 and 0.10 m) with 22 episodes each (≈ the 15 spaces' 2,010),
# and DAgger rounds driven on the same 90 (docs/results.md, "The learned agents").
defaults:
  - cpu_onecycle
name: cpu_wide90_${model.name}
data:
  name: wide90_rear
  spaces: train_wide_90
  episodes_per_space: 22
dagger:
  spaces: train_wide_90
  episodes_per_space: 1       # 90 a round (the 15 spaces' default: 4 each, 60)
