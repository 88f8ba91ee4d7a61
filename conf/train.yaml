# Training (python train.py): the configured data is generated first when its shards are
# missing (neural_rmp.data.generate.ensure_shards).
defaults:
  - vehicle: minirccar
  - expert: default
  - planner: default
  - rollout: default
  - laser: default
  - data: cpu
  - override hydra/launcher: joblib
  - override hydra/job_logging: stdout
  - _self_

output_dir: ${hydra:runtime.output_dir}

hydra:
  run:
    dir: outputs/train/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  sweep:
    dir: multirun/train/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  job:
    chdir: false
