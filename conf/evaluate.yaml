# Closed-loop evaluation (python evaluate.py): the paper's protocol (docs/reference.md, "Episodes, planner and outcomes");
# agent= (conf/agent/) picks who drives.
defaults:
  - vehicle: minirccar
  - expert: default
  - planner: default
  - rollout: default
  - laser: default
  - map_conditioning: default
  - agent: expert        # expert | rmp | depth | controls (conf/agent/: the learned heads need ckpt;
                         # agent=expert also selects expert=building, rollout.recovery=maneuver)
  - override hydra/launcher: joblib     # -m sweeps run in parallel locally
  - override hydra/job_logging: stdout
  - _self_

ckpt: null               # learned agents: a train.py checkpoint or an exported .onnx, or a list (mean ± std)
device: cpu              # torch device of the learned agents' network
rmp_metric: raw          # rmp head: raw (the predicted metrics as they are, the paper) | psd
                         # (each projected onto the positive semi-definite cone before the solve)
learned_escape: false    # learned agents get the expert's deadlock escape waypoint (expert.escape_after)
learned_brake_guard: null  # m/s²: learned agents' forward speed capped at what this deceleration sheds
                           # within the free distance ahead in the laser scan (expert.brake_guard's
                           # rule for a learned command; null: off, the paper's protocol)
learned_obstacle_rmps: null  # weight w: an rmp head's per-point RMPs combined with the expert's
                             # obstacle RMPs of what the car senses (the laser, the blind sector
                             # cast on the map as expert.rear_sensing says), scaled by w, before
                             # the solve (null: off, the paper's protocol)
torch_threads: 1         # per evaluating process (spaces run in parallel with n_jobs)
spaces: holdout          # holdout | train | all | a list of names or ROS map .yaml paths
episodes: 200            # per space
seed: 0
n_jobs: auto             # spaces evaluated in parallel processes (auto: every usable core;
                         # the same results for any count)
plot_episodes: 12        # trajectories drawn per space
video_episodes: 0        # the first K episodes per space recorded as record says
record: mp4              # mp4: film_SPACE_K.mp4 + rmps_SPACE.png | mcap: episode_SPACE_K/, a ROS 2
                         # bag in MCAP storage for Foxglove (map, TF, odometry, scan, camera,
                         # path, waypoint, commands, RMP markers; with video_episodes=0 the first
                         # episode) | both
min_path_length: 3.0     # m between start and goal along the planned path
start_heading: uniform   # uniform in [0, 2 pi) (the paper) | path (along the planned path) | behind
slam_episodes: building  # SLAM maps: start/goal pairs drawn in the building each was made of,
                         # the same whatever the conditioning (pairs the map's planner cannot
                         # join count as unmapped or unreachable) | map (drawn on the map as loaded)
start_clearance: null    # m from obstacles for starts and goals (null: vehicle radius + 0.05)
log_to_run: false        # true: also log the evaluation into the TensorBoard of the train.py
                         # run each checkpoint came from (evaluate/LABEL/... scalars, the table)
output_dir: ${hydra:runtime.output_dir}

hydra:
  run:
    dir: outputs/evaluate/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  sweep:
    dir: multirun/evaluate/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  job:
    chdir: false
