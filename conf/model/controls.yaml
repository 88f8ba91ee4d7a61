# The controls head: predicts [v-dot, psi-dot] directly.
defaults:
  - rmp
  - _self_
name: controls
net:
  head: controls
