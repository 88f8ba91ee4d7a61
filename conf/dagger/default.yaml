# DAgger (neural_rmp.training.dagger): from the second epoch, a growing share of DAgger samples.
name: default
enabled: true
start_epoch: 1              # first epoch (0-based) trained with DAgger data (the paper: the 2nd)
spaces: train               # where the learner drives
episodes_per_space: 4       # per round
cars: 16                    # driven side by side
n_jobs: auto                # processes collecting a round's spaces, each with a copy of the
                            # network (auto: every usable core; a network on a GPU collects in
                            # the training process)
max_steps: 600              # steps of rollout.dt per DAgger episode
min_steps: 10               # shorter episodes are dropped (collided ones are kept: DAgger wants them)
seed: 1000
run: ${name}_s${seed}      # DAgger shards are this run's own (dagger-RUN-SPACE_rRR_...); resuming
                            # (ckpt_path=last, same name and seed) finds them again; runs of
                            # one -m sweep that share name and seed need their own (as
                            # hparams_search=optuna does: ..._trial${hydra:job.num})
beta:                       # probability that the expert's command is executed, per car and step
  kind: exponential         # constant | linear | exponential | growing
  start: 0.5
  end: 0.0
  rounds: 5
  decay: 0.5
share:                      # share of an epoch's samples drawn from DAgger rounds
  kind: growing             # the paper's growing share: start + (end - start) (k + 1) / (k + 2)
  start: 0.0
  end: 0.6
  rounds: 5
  decay: 0.5
cap_frames: 200000          # most DAgger frames trained on (newest rounds first); null: all
takeover_distance: null     # m: the expert drives when an obstacle is closer (null: off)
failure_weight: 1           # DAgger frames of episodes that ended stuck or in a collision are drawn
                            # this many times as often as the others (1: all alike, the paper)
start_heading: uniform      # the learner's starts: uniform (as the expert data) | behind (facing
                            # away from the path: the manoeuvre learned agents fail most) | path
turn_round: drive           # with data.turn_round=maneuver: drive (the planned manoeuvre drives the
                            # learner's turn-round states, as in the expert data) | label (the
                            # learner drives them; each state facing more than
                            # rollout.turn_round_angle off its waypoint is labelled with the first
                            # command of a manoeuvre planned from it)
