# The main job (python -m neural_rmp): for now the expert driving scripted scenarios.
defaults:
  - vehicle: minirccar
  - expert: default
  - override hydra/job_logging: stdout
  - _self_

dt: 0.1                # control period, s (the authors' 10 Hz)
scenarios: [goal_ahead, goal_behind, goal_side, facing_wall, corridor]
max_steps: 600         # per scenario, steps of dt
output_dir: ${hydra:runtime.output_dir}

hydra:
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  job:
    chdir: false
