# The authors' "minirccar" (docs/reference.md, "Vehicles" and "Control points"): the car of the released Gibson-trained agent.
# Robot frame: origin at the wheelbase midpoint, x forward, y left.
name: steering_huge
wheelbase: 0.16            # L, m
steering_limit: 7.0        # |steering angle| bound, rad
steering_rate_limit: 3.2   # |steering rate| bound applied by the expert, rad/s
speed_cap: null            # |speed| bound, m/s (null: none; cruise ~ alpha/beta = 0.9 m/s emerges)
laser_mount: [0.08, 0.0]   # laser origin in the robot frame, m
head_index: 0              # control point that carries the heading RMP
# 12 control points on the body outline, in outline order (head, left side, rear, right side).
# Columns: x (m), y (m), obstacle RMP, goal RMP, obstacle accel gain, combined accel gain.
control_points:
  - [0.18, 0.0, true, true, 25.0, 0.5]      # 0 head
  - [0.13, 0.08, true, true, 1.0, 3.0]      # 1 front left
  - [0.065, 0.08, true, false, 1.0, 1.0]    # 2
  - [0.0, 0.08, true, false, 1.0, 1.0]      # 3
  - [-0.065, 0.08, true, false, 1.0, 1.0]   # 4
  - [-0.13, 0.08, false, false, 1.0, 1.0]   # 5 rear left (blind: no RMP)
  - [-0.13, 0.0, false, false, 1.0, 1.0]    # 6 rear
  - [-0.13, -0.08, false, false, 1.0, 1.0]  # 7 rear right
  - [-0.065, -0.08, true, false, 1.0, 1.0]  # 8
  - [0.0, -0.08, true, false, 1.0, 1.0]     # 9
  - [0.065, -0.08, true, false, 1.0, 1.0]   # 10
  - [0.13, -0.08, true, true, 1.0, 3.0]     # 11 front right
# RMP gains the authors tuned for this car.
gains:
  obstacle_repel_gain: 0.2    # k of the obstacle RMP, m^2/s^2 (a ~ k/d)
  head_gain: 1.5              # G of the heading RMP, 1/(m s^2): a = G (g_y - D w) r
  head_damping: 5.0           # D of the heading RMP, m s/rad: turns the yaw rate w into metres
