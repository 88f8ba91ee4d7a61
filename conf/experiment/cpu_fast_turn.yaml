# @package _global_
# experiment=cpu_fast with labels that turn round: in the expert's data and in every DAgger
# round a car in a turn-round state (its waypoint more than rollout.turn_round_angle off the
# nose, slower than turn_round_speed) drives a manoeuvre planned onto its path, and those frames
# are labelled with the plan's command (data.turn_round=maneuver; docs/results.md, "Out of
# distribution"). The plans keep 0.10 m from obstacles (rollout.maneuver_margin; chosen on the
# validation protocol and novel_tuning: at 0.02 m the learned agent reversed into walls). The
# agent it trains drives without any planner.
defaults:
  - cpu_fast
name: cpu_fast_turn_${model.name}
data:
  name: cpu_rear_turn10
  turn_round: maneuver
rollout:
  maneuver_margin: 0.10
