# @package _global_
# Hyper-parameter search with Optuna (hydra-optuna-sweeper), as the lightning-hydra-template:
#   python train.py -m hparams_search=optuna experiment=cpu_e6 model=rmp   # the 6-epoch schedule: quicker trials
#   python train.py -m hparams_search=optuna experiment=smoke hydra.sweeper.n_trials=2
# Each trial is one training; train.py returns the value of `optimized_metric` from its final
# metrics (validation loss by default; `closed_loop/reached_pct` with direction maximize when
# callbacks.closed_loop is on). The sweep writes runs/optuna/NAME/TIME/optimization_results.yaml
# and one directory per trial named by its overrides.
defaults:
  - override /hydra/sweeper: optuna

optimized_metric: val/loss
dagger:
  run: ${name}_s${seed}_trial${hydra:job.num}   # each trial collects its own DAgger rounds

hydra:
  mode: MULTIRUN
  sweep:
    dir: ${paths.runs_dir}/optuna/${name}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}_${hydra.job.override_dirname}
  sweeper:
    _target_: hydra_plugins.hydra_optuna_sweeper.optuna_sweeper.OptunaSweeper
    storage: null           # e.g. sqlite:///runs/optuna.db to resume a study
    study_name: ${name}
    n_jobs: 1               # trials one after the other (each training uses all cores)
    direction: minimize
    n_trials: 20
    sampler:
      _target_: optuna.samplers.TPESampler
      seed: ${seed}
      n_startup_trials: 8
    params:
      model.module.lr: tag(log, interval(1e-4, 3e-3))
      model.module.gamma: interval(0.5, 1.0)
      model.module.weight_decay: choice(0.0, 1e-5, 1e-4)
      data.loader.batch_size: choice(32, 64, 128)
