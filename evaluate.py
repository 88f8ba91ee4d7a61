"""Closed-loop evaluation (the paper's Table 1 protocol): ``python evaluate.py agent=expert``.

    python evaluate.py agent=expert spaces=holdout episodes=200 seed=0
    python evaluate.py spaces=[home_h1,path/to/map.yaml] expert=reference
    python evaluate.py -m expert=reference,default        # a sweep, run in parallel (joblib)

Writes into the run directory metrics.json (per space and mean, Wilson 95 % intervals,
per-episode rows), table.md (reached % / collision % like the paper's Table 1) and
trajectories_SPACE.png (like the paper's Fig. 8).
"""

from neural_rmp.cli.evaluate import main

if __name__ == "__main__":
    main()
