# The depth head: predicts the 50-beam scan; the expert drives from the prediction.
defaults:
  - rmp
  - _self_
name: depth
net:
  head: depth
