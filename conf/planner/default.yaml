# The project's default: the authors' planner, with a waypoint line that keeps 0.3 m from
# obstacles, so the waypoint never sits behind a door frame or a corner the car would cut
# (docs/results.md, "The expert in closed loop").
defaults:
  - reference
  - _self_

name: default
visibility_clearance: 0.3   # m
