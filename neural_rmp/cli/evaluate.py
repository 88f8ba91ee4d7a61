"""Closed-loop evaluation (the paper's Table 1 protocol): ``python evaluate.py agent=expert``.

    python evaluate.py agent=expert spaces=holdout episodes=200 seed=0
    python evaluate.py spaces=[home_h1,path/to/map.yaml] expert=reference
    python evaluate.py -m expert=reference,default        # a sweep, run in parallel (joblib)

Writes into the run directory metrics.json (per space and mean, Wilson 95 % intervals,
per-episode rows), table.md (reached % / collision % like the paper's Table 1) and
trajectories_SPACE.png (like the paper's Fig. 8).
"""

from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from neural_rmp.config import ConfigError, config_dir, one_line
from neural_rmp.sim.maps.floorplan import FloorplanError
from neural_rmp.sim.planning.planner import NoPathError


@hydra.main(config_path=str(config_dir()), config_name="evaluate", version_base="1.3")
def main(cfg: DictConfig) -> None:
    from neural_rmp.eval.closed_loop import evaluate

    try:
        metrics = evaluate(cfg)
    except (ConfigError, FloorplanError, NoPathError) as exc:
        print(f"error: {one_line(exc)}", file=sys.stderr)
        sys.exit(2)
    for name, s in metrics["spaces"].items():
        print(f"{name:<12} reached {100 * s['reached']:5.1f} %  collision "
              f"{100 * s['collision']:5.1f} %  stuck {100 * s['stuck']:5.1f} %  "
              f"timeout {100 * s['timeout']:5.1f} %  SPL {s['spl']:.3f}")
    m = metrics["mean"]
    print(f"{'mean':<12} reached {100 * m['reached']:5.1f} %  collision "
          f"{100 * m['collision']:5.1f} %  ({m['episodes']} episodes)")
    print(f"results: {cfg.output_dir}")


if __name__ == "__main__":
    main()
