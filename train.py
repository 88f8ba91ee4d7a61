"""Train a network head (rmp | depth | controls) with Lightning, Hydra and DAgger.

    python train.py data=cpu        # generates the data's missing shards first

The data part is built (issue 4): the configured shards are generated when missing. The
networks and the training loop are not built yet (issue 5): after the data it exits with one
line saying so.
"""

import sys

import hydra
from omegaconf import DictConfig

from neural_rmp.config import ConfigError, config_dir
from neural_rmp.data.shards import ShardError


@hydra.main(config_path=str(config_dir()), config_name="train", version_base="1.3")
def main(cfg: DictConfig) -> None:
    from neural_rmp.data.generate import ensure_shards

    try:
        manifest = ensure_shards(cfg)
    except (ConfigError, ShardError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
    frames = sum(r.frames for r in manifest.values())
    print(f"data: {len(manifest)} shards, {frames} frames in {cfg.data.dir}")
    print("train.py: training not built yet — needs the networks with Lightning training and "
          "DAgger (issue 5); the data is ready.", file=sys.stderr)
    sys.exit(2)


if __name__ == "__main__":
    main()
