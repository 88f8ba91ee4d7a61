"""Train a network head (rmp | depth | controls) with Lightning, Hydra and DAgger.

    python train.py experiment=smoke                   # seconds: the test suite's run
    python train.py experiment=cpu model=rmp           # a working agent on 2 CPU cores
    python train.py -m experiment=cpu model=rmp,depth,controls
    python train.py experiment=cpu model=rmp ckpt_path=last          # resume
    python train.py experiment=paper trainer=gpu                     # the paper's scale

The configured data (``data=``) is generated first when its shards are missing. Each run
writes runs/NAME/TIME/: checkpoints/{last,best}.ckpt, tensorboard/, config.yaml, metrics.json.
"""

from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from neural_rmp.config import ConfigError, config_dir, one_line
from neural_rmp.data.shards import ShardError
from neural_rmp.models.module import NonFiniteLossError


@hydra.main(config_path=str(config_dir()), config_name="train", version_base="1.3")
def main(cfg: DictConfig) -> float | None:
    """One training run; returns the final value of ``optimized_metric`` (for sweepers such
    as Optuna's), or None when that key is null."""
    from neural_rmp.training.run import optimized_value, train

    try:
        metrics, _ = train(cfg)
        value = optimized_value(cfg, metrics)
    except (ConfigError, ShardError, NonFiniteLossError) as exc:
        print(f"error: {one_line(exc)}", file=sys.stderr)
        sys.exit(2)
    shown = {k: round(v, 4) for k, v in metrics.items() if k.startswith("val/")}
    print(f"trained {cfg.name}: epoch {metrics['epoch']}, {shown}")
    print(f"run directory: {cfg.output_dir}")
    return value


if __name__ == "__main__":
    main()
