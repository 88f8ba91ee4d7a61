# The main job's data (python -m neural_rmp): a small expert dataset from all 15 train spaces at
# 64 x 64 (about 240 trajectories, 45,000 frames; about a minute on 2 cores). Re-runs reuse it.
defaults:
  - cpu
  - _self_

name: demo
episodes_per_space: 16
looks: 1                    # one look per space (the cpu profile's 4 looks are for a working agent;
                            # the timing in docs/results.md, "The main job", is with one)
