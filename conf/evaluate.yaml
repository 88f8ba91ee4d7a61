# Closed-loop evaluation (python evaluate.py): the paper's protocol (REFERENCE.md §7).
defaults:
  - vehicle: minirccar
  - expert: default
  - planner: default
  - override hydra/launcher: joblib     # -m sweeps run in parallel locally
  - override hydra/job_logging: stdout
  - _self_

agent: expert            # expert (learned heads: rmp | depth | controls come with issue 6)
spaces: holdout          # holdout | train | all | a list of names or ROS map .yaml paths
episodes: 200            # per space
seed: 0
n_jobs: 1                # spaces evaluated in parallel processes (joblib)
plot_episodes: 12        # trajectories drawn per space
min_path_length: 3.0     # m between start and goal along the planned path
start_heading: uniform   # uniform in [0, 2 pi) (the paper) | path (along the planned path)
start_clearance: null    # m from obstacles for starts and goals (null: vehicle radius + 0.05)
rollout:
  dt: 0.1                # control period, s
  max_steps: 2000        # timeout, steps
  goal_tolerance: 1.5    # reached within this many vehicle radii of the goal
  stuck_time: 10.0       # s without progress
  progress_step: 0.05    # m that count as progress
  collision_margin: 0.0  # m added around the footprint
laser:
  beams: 50
  fov_min: -120.0        # deg
  fov_step: 4.8          # deg
  max_range: 50.0        # m
  height: 0.2            # m above the floor
  noise_std: 0.0         # m (reference: noiseless)
  dropout: 0.0           # probability a beam returns nothing
  backend: analytic      # analytic (compiled 2-D cast) | pybullet (rayTestBatch)
output_dir: ${hydra:runtime.output_dir}

hydra:
  run:
    dir: outputs/evaluate/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  sweep:
    dir: multirun/evaluate/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  job:
    chdir: false
