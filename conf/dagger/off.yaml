defaults:
  - default
  - _self_
name: off
enabled: false
