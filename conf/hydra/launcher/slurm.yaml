# @package hydra.launcher
# A SLURM cluster through submitit (hydra-submitit-launcher), for training and generation:
#   python train.py -m hydra/launcher=slurm experiment=paper model=rmp,controls \
#       hydra.launcher.partition=gpu
#   python -m neural_rmp.data.generate -m hydra/launcher=slurm data=paper \
#       data.workers=16 'data.worker=range(16)' hydra.launcher.gpus_per_node=0
# Logs and submission scripts go to the sweep directory's .submitit/.
defaults:
  - submitit_slurm

partition: null             # your cluster's partition (null: its default)
timeout_min: 720
nodes: 1
tasks_per_node: 1
gpus_per_node: 1
cpus_per_task: 8
mem_gb: 64
array_parallelism: 16       # jobs of one sweep running at once
setup: []                   # shell lines run before each job, e.g. ["source .venv/bin/activate"]
