model_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${output_dir}/checkpoints
  filename: best
  monitor: val/loss
  mode: min
  save_top_k: 1
  save_last: false          # last.ckpt is its own callback: Lightning >= 2.6 writes save_last
                            # only on epochs that also saved a best checkpoint
  auto_insert_metric_name: false
last_checkpoint:            # checkpoints/last.ckpt after every epoch: resume with ckpt_path=last
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${output_dir}/checkpoints
  filename: last
  monitor: null
  save_top_k: 1
  enable_version_counter: false
epoch_checkpoints:          # checkpoints/epoch_E.ckpt (E from 0) every every_n_epochs epochs, all
  _target_: neural_rmp.training.checkpoints.EpochCheckpoint   # kept: to compare the epochs of
  dirpath: ${output_dir}/checkpoints   # one run in closed loop; 0: off
  filename: epoch_{epoch}
  monitor: null
  save_top_k: -1
  every_n_epochs: 0
  auto_insert_metric_name: false
lr_monitor:
  _target_: lightning.pytorch.callbacks.LearningRateMonitor
  logging_interval: epoch
progress_bar:
  _target_: lightning.pytorch.callbacks.TQDMProgressBar
  refresh_rate: 10
closed_loop:                # after each validation: the network drives held-out episodes of
  _target_: neural_rmp.training.driving.ClosedLoopCallback   # the train spaces (TensorBoard
  spaces: train             # closed_loop/*_pct); never holdout spaces
  episodes_per_space: 2
  every_n_epochs: 1
  seed: 2718                # start/goal pairs of their own (not the data's nor DAgger's)
  max_steps: null           # null: rollout.max_steps
  start_heading: uniform
  enabled: true
  n_jobs: auto              # processes driving the spaces (auto: every usable core)
