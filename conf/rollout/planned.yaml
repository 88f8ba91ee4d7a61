# rollout=planned: the closed loop of rollout=default with the planner's help for any agent, the
# "learned + planned" rows of docs/results.md: a car in a turn-round state (slower than
# turn_round_speed, its waypoint more than turn_round_angle off the nose) drives a manoeuvre
# planned onto its path (turn_round=maneuver), and a car that makes no progress for stuck_time
# drives one too (recovery=maneuver). The paper's protocol is rollout=default.
defaults:
  - default
turn_round: maneuver
recovery: maneuver
