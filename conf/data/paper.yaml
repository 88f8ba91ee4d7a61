# The paper's data (docs/reference.md, "Data, labels, networks and training"): 60,000 expert trajectories from the 15 train spaces,
# 224 x 224 images. About 12 million frames; run it spread over workers, e.g. on SLURM:
#   python -m neural_rmp.data.generate -m data=paper data.workers=64 'data.worker=range(64)' \
#       hydra/launcher=submitit_slurm            (needs: pip install hydra-submitit-launcher)
defaults:
  - cpu
  - _self_

name: paper
episodes_per_space: 4000
workers: 16
cars: 8
max_steps: 2000
min_steps: 200
compression: lzf
looks: 1                    # the paper's lighting-only randomisation (data.looks=4: the cpu
                            # profile's colour/texture randomisation)
camera:
  width: 224
  height: 224
  fov_horizontal: 120.0     # the paper's real car
  fov_vertical: 120.0
