# The structured rmp head: only the obstacle RMPs are learned; the goal and heading RMPs are
# computed in closed form from the waypoint and odometry at run time (neural_rmp.heads).
defaults:
  - rmp
  - _self_

name: rmp_obstacle
net:
  head: rmp_obstacle
