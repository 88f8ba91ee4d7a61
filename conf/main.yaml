# The main job (python -m neural_rmp): the expert on scripted scenarios, then in closed loop on
# holdout spaces in pybullet (a short evaluate.py run).
defaults:
  - vehicle: minirccar
  - expert: default
  - override hydra/job_logging: stdout
  - _self_

dt: 0.1                # control period, s (the authors' 10 Hz)
scenarios: [goal_ahead, goal_behind, goal_side, facing_wall, corridor]
max_steps: 600         # per scenario, steps of dt
# A short closed-loop evaluation (conf/evaluate.yaml with these overrides; [] skips it).
evaluation:
  spaces: [home_h1, office_h1]
  episodes: 20
  overrides: []        # more evaluate.py overrides, e.g. [planner=reference]
output_dir: ${hydra:runtime.output_dir}

hydra:
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  job:
    chdir: false
