# Expert data generation (python -m neural_rmp.data.generate): rollouts of the expert in the
# configured spaces, written as HDF5 shards (data/README.md). Spread over workers with
#   python -m neural_rmp.data.generate -m data.workers=2 data.worker=0,1
defaults:
  - vehicle: minirccar
  - expert: default
  - planner: default
  - rollout: default
  - laser: default
  - map_conditioning: default
  - data: cpu
  - override hydra/launcher: joblib     # -m sweeps run in parallel locally
  - override hydra/job_logging: stdout
  - _self_

hydra:
  run:
    dir: outputs/generate/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  sweep:
    dir: multirun/generate/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  job:
    chdir: false
