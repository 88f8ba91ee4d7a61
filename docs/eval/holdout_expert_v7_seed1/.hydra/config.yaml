vehicle:
  name: minirccar
  wheelbase: 0.16
  steering_limit: 0.36
  steering_rate_limit: 3.2
  speed_cap: null
  laser_mount:
  - 0.08
  - 0.0
  head_index: 0
  control_points:
  - - 0.18
    - 0.0
    - true
    - true
    - 25.0
    - 0.5
  - - 0.13
    - 0.08
    - true
    - true
    - 1.0
    - 3.0
  - - 0.065
    - 0.08
    - true
    - false
    - 1.0
    - 1.0
  - - 0.0
    - 0.08
    - true
    - false
    - 1.0
    - 1.0
  - - -0.065
    - 0.08
    - true
    - false
    - 1.0
    - 1.0
  - - -0.13
    - 0.08
    - false
    - false
    - 1.0
    - 1.0
  - - -0.13
    - 0.0
    - false
    - false
    - 1.0
    - 1.0
  - - -0.13
    - -0.08
    - false
    - false
    - 1.0
    - 1.0
  - - -0.065
    - -0.08
    - true
    - false
    - 1.0
    - 1.0
  - - 0.0
    - -0.08
    - true
    - false
    - 1.0
    - 1.0
  - - 0.065
    - -0.08
    - true
    - false
    - 1.0
    - 1.0
  - - 0.13
    - -0.08
    - true
    - true
    - 1.0
    - 3.0
  gains:
    obstacle_repel_gain: 0.2
    head_gain: 1.5
    head_damping: 5.0
expert:
  name: default
  jacobian: reference
  goal_attraction_gain: 0.27
  goal_damping: 0.3
  goal_epsilon: 0.01
  obstacle_damping: 0.2
  obstacle_offset: 0.1
  obstacle_epsilon: 0.001
  obstacle_metric_scale: 0.0625
  obstacle_metric_decay: 9.0
  obstacle_metric_offset: 0.49
  obstacle_cutoff: 2.5
  rcond: 1.0e-15
  backend: fused
  rear_sensing: map
  rear_beams: 25
  memory_time: 3.0
  all_points_avoid: true
  rear_obstacle_gain: 3.0
  head_damping: 2.5
  escape_after: 3.0
  escape_time: 2.0
  escape_speed: 0.05
  reverse_speed_limit: 0.3
  reverse_limit_time: 0.1
  extra_rmps: {}
planner:
  name: default
  inflation_radius: 0.15
  soft_radius: 0.45
  soft_weight: 4.0
  lookahead: 5.0
  visibility_clearance: 0.3
  clearance_at_robot: false
  waypoint_stride: 1
rollout:
  dt: 0.1
  max_steps: 2000
  goal_tolerance: 1.5
  stuck_time: 10.0
  progress_step: 0.05
  collision_margin: 0.0
  threads: 1
laser:
  beams: 50
  fov_min: -120.0
  fov_step: 4.8
  max_range: 50.0
  height: 0.2
  noise_std: 0.0
  dropout: 0.0
  backend: analytic
agent: expert
ckpt: null
device: cpu
rmp_metric: raw
learned_escape: false
torch_threads: 1
spaces: holdout
episodes: 200
seed: 1
n_jobs: 2
plot_episodes: 12
video_episodes: 0
min_path_length: 3.0
start_heading: uniform
start_clearance: null
output_dir: ${hydra:runtime.output_dir}
