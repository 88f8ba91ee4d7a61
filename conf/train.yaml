# Training (python train.py): config groups in the lightning-hydra-template way. The configured
# data is generated first when its shards are missing.
#   python train.py experiment=cpu model=rmp
#   python train.py -m experiment=cpu model=rmp,depth,controls
#   python train.py experiment=cpu model=rmp ckpt_path=last     # resume the newest run of NAME
defaults:
  - vehicle: minirccar
  - expert: default
  - planner: default
  - rollout: default
  - laser: default
  - map_conditioning: default
  - data: cpu
  - model: rmp
  - dagger: default
  - trainer: default
  - callbacks: default
  - logger: tensorboard
  - paths: default
  - _self_
  - experiment: null
  - hparams_search: null
  - debug: null
  - override hydra/launcher: one_at_a_time   # -m sweeps train one after the other
  - override hydra/job_logging: stdout

name: ${model.name}         # run name: runs/NAME/TIME
seed: 0
ckpt_path: null             # null | last (newest runs/NAME/*/checkpoints/last.ckpt) | a path
init_from: null            # fine-tuning: start from this checkpoint's network (weights and
                            # normalisation; its model config replaces model.net), new optimiser
output_dir: ${hydra:runtime.output_dir}
profile: false              # true: profile.json in the run directory, the fit's time by phase
                            # (optimiser steps, data loading, DAgger, validation, driving check,
                            # checkpoints; Lightning's SimpleProfiler)
optimized_metric: val/loss  # what train.py returns (a key of metrics.json's metrics), for sweepers


hydra:
  run:
    dir: ${paths.runs_dir}/${name}/${now:%Y-%m-%d_%H-%M-%S-%f}
  sweep:
    dir: ${paths.runs_dir}
    subdir: ${name}/${now:%Y-%m-%d_%H-%M-%S-%f}_${hydra.job.override_dirname}
  job:
    chdir: false
    config:
      override_dirname:     # sweep directories named by their overrides, without paths
        kv_sep: "="
        item_sep: ","
        exclude_keys: [experiment, hparams_search, ckpt_path, init_from, data.dir,
                       paths.runs_dir, name, hydra.sweeper.n_trials, hydra/launcher]
