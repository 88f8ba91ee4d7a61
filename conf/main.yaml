# The main job (python -m neural_rmp): the whole pipeline on the embedded default, about 15 min
# on 2 CPU cores. The expert drives the scripted scenarios; a small expert dataset is generated
# (data/demo, kept for re-runs); the three heads are trained (train.py experiment=demo); the
# expert and the heads drive the same closed-loop episodes on holdout spaces (Table 1 and
# comparison figures); each head is exported to ONNX with the parity check against torch.
#   python -m neural_rmp stages=[scenarios]                  # the expert alone, seconds
#   python -m neural_rmp heads=[rmp] evaluation.episodes=50
defaults:
  - vehicle: minirccar
  - expert: default
  - override hydra/job_logging: stdout
  - _self_

stages: [scenarios, data, train, evaluate, export]
heads: [rmp, depth, controls]
dt: 0.1                # control period of the scripted scenarios, s (the authors' 10 Hz)
scenarios: [goal_ahead, goal_behind, goal_side, facing_wall, corridor]
max_steps: 600         # per scenario, steps of dt
train_overrides: [experiment=demo]   # train.py overrides for every head (the data included);
                                     # on the command line quote each: "train_overrides=['experiment=smoke']"
# Closed loop (conf/evaluate.yaml with these settings): the expert and every trained head.
evaluation:
  spaces: [home_h1, office_h1]
  episodes: 25         # per space
  n_jobs: auto         # spaces evaluated in parallel processes (auto: every usable core)
  overrides: []        # more evaluate.py overrides, e.g. [planner=reference]
export_overrides: [parity.frames=32]   # export_tensorrt.py overrides
output_dir: ${hydra:runtime.output_dir}

hydra:
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  job:
    chdir: false
