# The authors' planner and waypoint rule (docs/reference.md, "Episodes, planner and outcomes").
name: reference
inflation_radius: 0.15      # m, impassable around obstacles (authors: 2-6 cells of 0.05 m)
soft_radius: 0.45           # m, paths pay more closer than this
soft_weight: 4.0            # extra cost per step at the inflation ring
lookahead: 5.0              # m of path (one point per cell; authors: 100 cells) the waypoint may run ahead
visibility_clearance: 0.05  # m the robot-to-waypoint line must keep from obstacles (authors: 0.05)
clearance_at_robot: false   # true: the line need only keep the robot's own clearance less a cell
visibility_along_path: false  # true: ... and at most the path's own least clearance up to the
                            # waypoint less a cell (the waypoint passes gaps the path squeezes through)
                            # when that is smaller (a robot near a wall still sees its path)
waypoint_stride: 1          # candidates per coarse step of the waypoint search (1: test every one;
                            # 4: ~3x fewer line tests, the same choice in 99.7 % of steps)
