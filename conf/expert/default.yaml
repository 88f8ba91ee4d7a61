# The project's default expert: the reference expert plus the improvements that measured
# better (docs/results.md). Only what differs from reference.yaml is listed here.
defaults:
  - reference
  - _self_

name: default
