# The authors' expert, faithfully (docs/reference.md, "The RMPs and their combination" and "Ackermann kinematics and the Jacobian"). Per-car gains (obstacle repel gain k,
# heading gain G and damping D, per-point gains) live in conf/vehicle/*.yaml.
name: reference
jacobian: reference            # reference (authors': no 1/L, no velocity terms) | exact
goal_attraction_gain: 0.18     # alpha, m/s^2 (goal RMP terminal speed alpha/beta = 0.9 m/s)
goal_damping: 0.2              # beta, 1/s
goal_epsilon: 0.01             # added to |g - x| in the goal RMP, m
obstacle_damping: 0.2          # eta, s/m: weight of the closing speed u.xdot in the obstacle RMP
obstacle_offset: 0.1           # gamma, dimensionless offset of the obstacle RMP
obstacle_epsilon: 0.001        # added to d in u = (o - x)/(d + eps) and k/(d + eps k), m
obstacle_metric_scale: 0.0625  # a_w of w(d) = a_w exp(-c (d - b)), dimensionless
obstacle_metric_decay: 9.0     # c, 1/m
obstacle_metric_offset: 0.49   # b, m
obstacle_cutoff: null          # m: obstacle points further from a control point are left out (null: none;
                               # at 2.5 m the weight w is 1e-8 of its value at b)
obstacle_closing_floor: 1.0    # s0: each obstacle point's metric x s0 + (1 - s0) clip(u.xdot / v_s, 0, 1),
                               # u.xdot the point's speed toward it (1: distance alone, the paper)
obstacle_closing_speed: 0.3    # v_s, m/s: closing at this speed or faster weighs in full
obstacle_surface: points       # points (each obstacle point on its own, the paper) | scan (the scan's
                               # points read as surfaces: weighed by the surface length each stands for,
                               # closing speed along the surface normal)
obstacle_surface_jump: 0.15    # m: neighbouring scan points further apart lie on different surfaces
obstacle_surface_length: 0.03  # m: the surface length a point of weight 1 stands for
rcond: 1.0e-15                 # relative pseudo-inverse cut-off (numpy.linalg.pinv's default)
backend: fused                 # fused (the whole solve compiled per car; with extra_rmps: numba) |
                               # numba (arrays, compiled obstacle sums) | numpy: equal to rounding
# Improvements over the authors' expert, all off here (see conf/expert/default.yaml):
rear_sensing: none             # none | map (cast the laser's blind sector on the known map) | memory
                               # | seen (only what the camera has seen: the realizable labels)
rear_beams: 25                 # beams filling the blind sector (4.8 deg apart, like the laser's)
memory_time: 3.0               # s of past scan points kept in the world frame (rear_sensing=memory)
seen_fov: 118.6                # deg: the camera's horizontal field of view (rear_sensing=seen)
seen_range: 4.0                # m: how far a beam in view sweeps space seen free (rear_sensing=seen)
seen_margin: 0.2               # m around the footprint taken as seen at the start (rear_sensing=seen)
all_points_avoid: false        # obstacle RMPs on every control point, the rear ones too
rear_obstacle_gain: 1.0        # obstacle accel gain of the points the vehicle table leaves blind
head_damping: null             # s m/rad, replaces the vehicle's heading-RMP damping D (null: keep it)
escape_after: 0.0              # s of standstill before backing out of a deadlock (0: never)
escape_time: 2.0               # s spent backing out
escape_speed: 0.02             # m/s: slower than this counts as standing still
reverse_speed_limit: null      # m/s: no command reverses faster, every head's too (null: no limit)
reverse_limit_time: 0.1        # s: ... measured this long ahead (the control period, rollout.dt)
forward_turn: null             # deg: a waypoint further round than this, with less than ...
forward_turn_clearance: 1.0    # ... m free straight behind, becomes a point ahead on its side
brake_guard: null              # m/s²: cap the forward speed at what this deceleration sheds within
                               # the free distance straight ahead (an unmapped wall stops the car)
brake_guard_path: strip        # strip (straight ahead) | arc (the band swept along the steered circle)
# Leaf RMPs added from config, NAME: {_target_: CLASS, points: [indices], ...}; e.g.
#   slow: {_target_: neural_rmp.rmp.leaves.SpeedLimitRMP, points: [0, 1, 11], max_speed: 0.5}
extra_rmps: {}
