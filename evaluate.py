"""Closed-loop evaluation of an agent on indoor spaces (the paper's Table 1).

Not built yet: it needs the pybullet spaces, sensors, planner and rollout engine (issue 3).
It exits with one line saying so and runs nothing. The expert can already be driven through
scripted scenarios with `python -m neural_rmp`.
"""

import sys

if __name__ == "__main__":
    print("evaluate.py: not built yet — needs the indoor spaces, laser, planner and rollout "
          "engine (issue 3); nothing was run. Try `python -m neural_rmp` for the expert on "
          "scripted scenarios.", file=sys.stderr)
    sys.exit(2)
