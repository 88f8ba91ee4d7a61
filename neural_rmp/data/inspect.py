"""Shard statistics and a picture of samples: ``python -m neural_rmp.data.inspect DIR``.

Prints per shard and per space the frames, episodes and dropped episodes, then the ranges of
the stored state and of the expert's labels over a random sample; writes ``DIR/samples.png``
(or ``--png``): camera images with, beside each, the scan and the expert's RMP labels drawn
top-down in the robot frame.
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from neural_rmp.config import ConfigError, compose, one_line
from neural_rmp.data.dataset import ShardDataset
from neural_rmp.data.shards import ShardError, read_manifest
from neural_rmp.ranges import check_ranges
from neural_rmp.rmp import Expert
from neural_rmp.rmp.packed import unpack_rmp


def shard_table(directory: Path) -> list[str]:
    manifest = read_manifest(directory)
    if not manifest:
        raise ShardError(f"{directory / 'manifest.json'}: no complete shards")
    lines = [f"{'shard':<34} {'frames':>8} {'episodes':>9} {'dropped':>8} {'MB':>8}"]
    per_space: dict[str, list[int]] = defaultdict(lambda: [0, 0, 0])
    for name, r in manifest.items():
        lines.append(f"{name:<34} {r.frames:>8} {r.episodes:>9} {r.dropped_episodes:>8} "
                     f"{r.bytes / 1e6:>8.1f}")
        totals = per_space[r.space]
        totals[0] += r.frames
        totals[1] += r.episodes
        totals[2] += r.dropped_episodes
    lines.append("")
    lines.append(f"{'space':<34} {'frames':>8} {'episodes':>9} {'dropped':>8}")
    for space, (frames, episodes, dropped) in sorted(per_space.items()):
        lines.append(f"{space:<34} {frames:>8} {episodes:>9} {dropped:>8}")
    frames = sum(v[0] for v in per_space.values())
    episodes = sum(v[1] for v in per_space.values())
    lines.append(f"{'total':<34} {frames:>8} {episodes:>9} "
                 f"{sum(v[2] for v in per_space.values()):>8}")
    return lines


def label_ranges(batch: dict[str, np.ndarray]) -> list[str]:
    accel, metric = unpack_rmp(batch["rmp"])
    rows = {
        "speed (m/s)": batch["speed"], "steering (rad)": batch["steering"],
        "yaw rate (rad/s)": batch["yaw_rate"],
        "waypoint distance (m)": np.hypot(*batch["waypoint"].T),
        "scan (m)": batch["depth"],
        "rmp |accel| (m/s^2)": np.hypot(accel[..., 0], accel[..., 1]),
        "rmp metric trace": metric[..., 0, 0] + metric[..., 1, 1],
        "controls v-dot (m/s^2)": batch["controls"][:, 0],
        "controls psi-dot (rad/s)": batch["controls"][:, 1],
    }
    lines = [f"{'quantity':<26} {'min':>10} {'mean':>10} {'max':>10}"]
    for name, values in rows.items():
        lines.append(f"{name:<26} {values.min():>10.3f} {values.mean():>10.3f} "
                     f"{values.max():>10.3f}")
    return lines


def samples_figure(dataset: ShardDataset, batch: dict[str, np.ndarray], columns: int = 4):
    """Camera image + top-down scan and RMP labels for each sample of ``batch``."""
    import matplotlib.pyplot as plt

    from neural_rmp.viz.rmp import draw_rmps, draw_scene

    n = len(batch["index"])
    rows = int(np.ceil(n / columns))
    fig, axes = plt.subplots(rows, 2 * columns, figsize=(4.2 * columns, 2.2 * rows),
                             squeeze=False)
    vehicle = dataset.expert.vehicle
    for k in range(rows * columns):
        image_ax, top_ax = axes[k // columns, 2 * (k % columns)], axes[k // columns,
                                                                        2 * (k % columns) + 1]
        image_ax.axis("off")
        top_ax.axis("off")
        if k >= n:
            continue
        image_ax.imshow(batch["images"][k])
        image_ax.set_title(f"#{batch['index'][k]} v={batch['speed'][k]:.2f}", fontsize=7)
        one = {key: value[k:k + 1] for key, value in batch.items()}
        obstacles, _ = dataset.labeller.obstacles(one)
        draw_scene(top_ax, vehicle.points, obstacles[0], batch["waypoint"][k])
        accel, metric = unpack_rmp(batch["rmp"][k])
        draw_rmps(top_ax, vehicle.points, accel, metric)
    fig.suptitle("camera; scan (grey), waypoint (star) and the expert's RMP labels "
                 "(acceleration lines, metric ellipses), robot frame", fontsize=9)
    fig.tight_layout()
    return fig


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("directory", type=Path, help="data directory with manifest.json")
    parser.add_argument("--png", type=Path, help="where to write the sample grid")
    parser.add_argument("--samples", type=int, default=12)
    parser.add_argument("--stats-samples", type=int, default=4096)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("overrides", nargs="*", help="config overrides, e.g. expert=reference")
    args = parser.parse_args(argv)
    try:
        print("\n".join(shard_table(args.directory)))
        cfg = compose("generate", args.overrides)
        check_ranges(cfg, "generate")
        dataset = ShardDataset(args.directory, Expert.from_config(cfg))
        rng = np.random.default_rng(args.seed)
        stats = np.sort(rng.choice(len(dataset), min(len(dataset), args.stats_samples),
                                   replace=False))
        print()
        print("\n".join(label_ranges(dataset.batch(stats, augment=False))))
        picked = np.sort(rng.choice(len(dataset), min(len(dataset), args.samples),
                                    replace=False))
        from neural_rmp.io import save_figure

        png = save_figure(samples_figure(dataset, dataset.batch(picked, augment=False)),
                          args.png or args.directory / "samples.png")
    except (ShardError, ConfigError) as exc:
        print(f"error: {one_line(exc)}", file=sys.stderr)
        return 2
    print(f"\nsample grid: {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
