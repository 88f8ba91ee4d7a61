# The full-circle depth head: the laser's scan and the labelling expert's rear beams through
# the laser's blind sector (needs data recorded with expert.rear_sensing=map).
defaults:
  - rmp
  - _self_

name: depth_all
net:
  head: depth_all
