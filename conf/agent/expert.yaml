# @package _global_
# agent=expert: the expert drives, with the settings for real buildings (docs/results.md, "The expert in real buildings"):
# expert=building (the brake guard, the closing-speed obstacle metric, the scan read as
# surfaces) and planned manoeuvres when it makes no progress. The expert that labels the
# training data is expert=default with recovery none (conf/generate.yaml); evaluate it with
#   evaluate.py agent=expert expert=default rollout.recovery=none
# and the authors' expert, the paper's protocol, with
#   evaluate.py agent=expert expert=reference planner=reference rollout.recovery=none
defaults:
  - override /expert: building
agent: expert
rollout:
  recovery: maneuver
