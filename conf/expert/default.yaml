# The project's default expert: the reference expert plus the improvements that measured
# better in closed loop (docs/results.md, "The expert in closed loop"). Only what differs from reference.yaml is listed.
defaults:
  - reference
  - _self_

name: default
rear_sensing: map        # the laser's blind sector cast on the known map: no more blind reversing
all_points_avoid: true   # the rear control points feel obstacles too ...
rear_obstacle_gain: 3.0  # ... three times as strongly as the side points (the head has 25)
escape_after: 3.0        # s of standstill before backing out of a wall-facing deadlock
escape_speed: 0.05       # m/s: creeping back and forth slower than this counts as standstill
head_damping: 2.5        # s m/rad: half the authors' D = 5 (minirccar); turns into doors sooner
goal_attraction_gain: 0.27  # alpha, m/s^2: 1.5x the authors' pull ...
goal_damping: 0.3           # beta, 1/s: ... at the same terminal speed alpha/beta = 0.9 m/s: the
                            # car turns round quicker; a 2x pull (0.36, 0.4) drives into a wall
                            # that hides its goal
reverse_speed_limit: 0.3    # m/s: never reverse faster (the quicker pull reversed into walls)
obstacle_cutoff: 2.5     # m: obstacle points further than this are left out (their weight is
                         # below 1e-8 of the weight at the cutoff's base distance)
