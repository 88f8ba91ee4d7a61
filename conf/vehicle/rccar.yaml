# The authors' larger "rccar" (docs/reference.md, "Vehicles" and "Control points"): 0.62 m x 0.33 m outline.
# Robot frame: origin at the wheelbase midpoint, x forward, y left.
name: rccar
wheelbase: 0.32            # L, m
steering_limit: 0.36       # |steering angle| bound, rad
steering_rate_limit: 3.2   # |steering rate| bound applied by the expert, rad/s
speed_cap: null            # |speed| bound, m/s (null: none)
laser_mount: [0.16, 0.0]   # laser origin in the robot frame, m
head_index: 0              # control point that carries the heading RMP
# Columns: x (m), y (m), obstacle RMP, goal RMP, obstacle accel gain, combined accel gain.
control_points:
  - [0.36, 0.0, true, true, 25.0, 0.5]       # 0 head
  - [0.26, 0.165, true, true, 1.0, 2.5]      # 1 front left
  - [0.13, 0.165, true, false, 1.0, 1.0]     # 2
  - [0.0, 0.165, true, false, 1.0, 1.0]      # 3
  - [-0.13, 0.165, true, false, 1.0, 1.0]    # 4
  - [-0.26, 0.165, false, false, 1.0, 1.0]   # 5 rear left (blind: no RMP)
  - [-0.26, 0.0, false, false, 1.0, 1.0]     # 6 rear
  - [-0.26, -0.165, false, false, 1.0, 1.0]  # 7 rear right
  - [-0.13, -0.165, true, false, 1.0, 1.0]   # 8
  - [0.0, -0.165, true, false, 1.0, 1.0]     # 9
  - [0.13, -0.165, true, false, 1.0, 1.0]    # 10
  - [0.26, -0.165, true, true, 1.0, 2.5]     # 11 front right
gains:
  obstacle_repel_gain: 0.16    # k of the obstacle RMP, m^2/s^2 (a ~ k/d)
  head_gain: 1.8              # G of the heading RMP, 1/(m s^2): a = G (g_y - D w) r
  head_damping: 10.0           # D of the heading RMP, m s/rad: turns the yaw rate w into metres
