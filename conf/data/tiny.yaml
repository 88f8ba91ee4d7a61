# A few short episodes in two train spaces: the test suite's data (seconds to generate).
defaults:
  - cpu
  - _self_

name: tiny
spaces: [home_01, office_01]
episodes_per_space: 3
cars: 3
max_steps: 200
looks: 1                    # 3 episodes per space: one look (the tests of data.looks set it)
min_steps: 10
loader:
  batch_size: 16
  num_workers: 0
  val_fraction: 0.2
