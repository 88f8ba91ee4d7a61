# The closed loop (neural_rmp.rollout.RolloutParams), shared by evaluation and data generation.
dt: 0.0                # control period, s
max_steps: 2000        # timeout, steps
goal_tolerance: 1.5    # reached within this many vehicle radii of the goal
stuck_time: 10.0       # s without progress
progress_step: 0.05    # m that count as progress
collision_margin: 0.0  # m added around the footprint
threads: 1             # numba threads for the compiled batch loops (same results for any count)
