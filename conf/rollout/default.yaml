# The closed loop (neural_rmp.rollout.RolloutParams), shared by evaluation and data generation.
dt: 0.1                # control period, s
max_steps: 2000        # timeout, steps
goal_tolerance: 1.5    # reached within this many vehicle radii of the goal
stuck_time: 10.0       # s without progress
progress_step: 0.05    # m that count as progress
collision_margin: 0.0  # m added around the footprint
threads: 1             # numba threads for the compiled batch loops (same results for any count)
recovery: none         # no progress for stuck_time: none ends the episode as stuck (the paper's
                       # protocol) | backup_replan (Nav2-like: back up, re-plan avoiding the place)
                       # | backup_turn (the same, backing up with the wheels turned away from the
                       # waypoint: the nose swings toward it, a three-point turn's reversing leg)
                       # | maneuver (a manoeuvre planned over the car's own motions — a
                       # three-point turn or more legs — to its path maneuver_ahead m on, headed
                       # along it; backup_replan's backing up where none is found)
recovery_attempts: 3   # recoveries per episode before it counts as stuck
recovery_direction: away  # backup_replan: forwards, straight, when the waypoint is behind the car
                          # (it got stuck reversing toward it), else backwards | back: always
                          # backwards (backup_turn always reverses)
backup_time: 1.5       # s backing up per recovery
backup_speed: 0.25     # m/s backwards
backup_turn_within: 15.0  # deg: backup_turn backs up straight when the waypoint is this near ahead
maneuver_ahead: 1.0     # m of path past the car where a planned manoeuvre ends
maneuver_margin: 0.02   # m a planned manoeuvre keeps from obstacles (on top of collision_margin)
maneuver_expansions: 3000  # poses the manoeuvre search expands before it gives up (a failed search
                           # costs about 1 s on one core)
maneuver_hold_check: false  # a planned step stops the manoeuvre only where the step itself would
                            # touch (the plan was checked step by step with maneuver_margin) |
                            # true: also where holding its controls 4 steps would
turn_round: none       # none | maneuver: a car in a turn-round state (slower than turn_round_speed,
                       # its waypoint more than turn_round_angle off the nose) drives a manoeuvre
                       # planned onto its path (as recovery=maneuver plans it), whatever the agent
                       # commands; data.turn_round switches it on for generated data
turn_round_angle: 90.0  # deg off the nose
turn_round_speed: 0.05  # m/s
turn_round_attempts: 3  # turn-rounds tried per episode
turn_round_toward: waypoint  # what must lie turn_round_angle off the nose: the waypoint | path (the
                             # pose the manoeuvre ends at, maneuver_ahead m along the path: ahead
                             # even where the waypoint is the car's own place, as at starts near walls)
turn_round_drive: true  # false: the agent drives its own turn-rounds and each state facing more than
                        # turn_round_angle off its waypoint is labelled by a plan from it (set by
                        # dagger.turn_round=label for DAgger rounds)
replan_radius: 0.6     # m around the stuck place the new plan avoids
replan_penalty: 500.0  # extra cost per step there (a finite cost: the only way stays open)
view_culling: auto     # the camera draws per view only the bodies it can see (TinyRenderer's cost
                       # grows with what it draws): on (the same images) | merged (also up to 16
                       # neighbouring boxes a body; images equal to rounding, about 1e-4 of the
                       # pixels) | off | auto (on for worlds of >= 200 bodies: SLAM and ROS maps;
                       # merged for >= 2,000 boxes: a large building's map)
