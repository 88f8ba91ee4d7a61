runs_dir: runs              # training runs: runs/NAME/TIME (checkpoints, tensorboard, metrics.json)
