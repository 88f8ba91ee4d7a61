# Lightning Trainer on the CPU.
_target_: lightning.pytorch.Trainer
accelerator: cpu
devices: 1
max_epochs: 6
precision: 32-true
log_every_n_steps: 20
num_sanity_val_steps: 0
default_root_dir: ${output_dir}
enable_model_summary: true
deterministic: false
gradient_clip_val: null
limit_train_batches: null
limit_val_batches: null
