# The expert for a building's own map (ROS / SLAM occupancy grids): the default expert plus the
# three settings chosen on the SLAM tuning maps (docs/results.md, "The expert in real buildings"). evaluate.py agent=expert
# uses it with rollout.recovery=maneuver (conf/agent/expert.yaml).
defaults:
  - default
  - _self_

name: building
brake_guard: 1.0             # m/s²: the forward speed capped at what this sheds within the free
                             # distance ahead (a door the map shows open but is closed stops the car)
obstacle_closing_floor: 0.2  # obstacles the car is not closing on weigh a fifth: it creeps through
                             # gaps little wider than itself instead of stopping at their mouth
obstacle_surface: scan       # the scan read as surfaces: a wall counts by how much of it is near and
                             # driving along one closes on none of it (narrow passages at speed)
