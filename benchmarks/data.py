"""Data speed: generated frames/s per core against the bare render rate, and loader samples/s
with labels and augmentation against the CPU profile's training rate.

    python benchmarks/data.py [--quick] [--json PATH]

Generation and rendering run on one core (threads=1), 64 x 64 (the cpu profile's camera), in
home_01 with the default expert; generated frames/s counts the frames stored in the shard
(target ≥ 80 % of the bare render rate). The loader reads the cpu profile's shards
(data/cpu; a freshly generated shard when they are absent) through a DataLoader with one worker
(the cpu profile's setting), batch 64, augmentation and expert labels on; the CPU profile's
training rate is the small CNN's optimiser steps on synthetic batches with 2 threads (target:
loader ≥ 3 × training).
"""

from __future__ import annotations

import common

CORE = common.pin_one_core()

import os  # noqa: E402
import shutil  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from omegaconf import open_dict  # noqa: E402

from neural_rmp.config import compose  # noqa: E402
from neural_rmp.data.generate import generate_shard  # noqa: E402
from neural_rmp.sim.spaces import registry  # noqa: E402
from neural_rmp.sim.world.sensors import Camera, CameraParams  # noqa: E402
from neural_rmp.sim.world.world import World  # noqa: E402

SPACE = "home_01"
ROOT = Path(__file__).resolve().parents[1]


def render_rate(size: int, quick: bool) -> float:
    space = registry()[SPACE]
    free = np.argwhere(space.floorplan.grid == 0)
    rng = np.random.default_rng(0)
    poses = space.floorplan.cell_to_world(free[rng.integers(len(free), size=64)])
    headings = rng.uniform(0, 2 * np.pi, 64)
    with World.from_space(space) as world:
        camera = Camera(world, CameraParams(size, size))
        k = iter(range(10**9))

        def one():
            i = next(k) % 64
            camera.render(float(poses[i, 0]), float(poses[i, 1]), float(headings[i]))

        return common.rate(one, 1, 0.5 if quick else 2.0, 3)


def generation_rate(episodes: int, directory: Path) -> tuple[float, int]:
    cfg = compose("generate", ["data=cpu", f"data.dir={directory}",
                               f"data.episodes_per_space={episodes}", "data.min_steps=0",
                               f"data.spaces=[{SPACE}]"])
    generate_shard(registry()["home_02"], compose(
        "generate", ["data=tiny", f"data.dir={directory}/warm", "data.episodes_per_space=1"]),
        show_progress=False)  # warm-up: compilation caches
    start = time.perf_counter()
    record = generate_shard(registry()[SPACE], cfg, show_progress=False)
    elapsed = time.perf_counter() - start
    return record.frames / elapsed, record.frames


def unpin() -> None:
    try:
        os.sched_setaffinity(0, set(range(os.cpu_count() or 1)))
    except (AttributeError, OSError):
        pass


def training_rate(quick: bool) -> float:
    import torch

    from neural_rmp.models.network import NavigationNet

    torch.set_num_threads(2)
    net = NavigationNet("rmp", "small_cnn")
    optimiser = torch.optim.Adam(net.parameters(), 3e-4)
    b = 64
    batch = {"image": torch.randint(0, 255, (b, 3, 64, 64), dtype=torch.uint8),
             "waypoint": torch.randn(b, 2), "local_velocity": torch.randn(b, 2),
             "yaw_rate": torch.randn(b)}
    target = torch.randn(b, 12, 5)

    def step():
        loss = (net(batch) - target).square().sum(dim=(1, 2)).mean()
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()

    return common.rate(step, b, 1.0 if quick else 4.0, 3)


def loader_rate(directory: Path, quick: bool, workers: int) -> float:
    from torch.utils.data import DataLoader, RandomSampler

    from neural_rmp.data.dataset import collate, dataset_from_config

    cfg = compose("train", [f"data.dir={directory}"])
    with open_dict(cfg):
        cfg.output_dir = "/tmp/unused"
    dataset = dataset_from_config(cfg, augment=True)
    sampler = RandomSampler(dataset, replacement=True, num_samples=10**9)
    loader = DataLoader(dataset, batch_size=64, sampler=sampler, num_workers=workers,
                        collate_fn=collate,
                        persistent_workers=workers > 0, prefetch_factor=4 if workers else None)
    it = iter(loader)
    for _ in range(5):
        next(it)  # start the workers
    batches = 40 if quick else 200
    start = time.perf_counter()
    for _ in range(batches):
        next(it)
    return 64 * batches / (time.perf_counter() - start)


def main() -> None:
    args = common.parser(__doc__.splitlines()[0]).parse_args()
    quick = args.quick
    rows = []
    results: dict = {"command": common.command_line(), "pinning": CORE, "space": SPACE,
                     "env": common.environment()}
    render = render_rate(64, quick)
    scratch = Path(tempfile.mkdtemp(prefix="neural_rmp_bench_data_"))
    try:
        generated, frames = generation_rate(8 if quick else 32, scratch / "gen")
        data_dir = ROOT / "data" / "cpu"
        if not (data_dir / "manifest.json").exists():
            data_dir = scratch / "gen"
        results.update(render_frames_per_s=render, generated_frames_per_s=generated,
                       generated_frames=frames, generation_ratio=generated / render)
        rows.append(["bare render frames/s, 64x64, one core", f"{render:,.0f}", "—"])
        rows.append(["generated frames/s stored, 64x64, one core", f"{generated:,.0f}",
                     f"≥ {0.8 * render:,.0f} (80 %)"])
        rows.append(["  generated / render", f"{generated / render:.1%}", "≥ 80 %"])
        unpin()
        train = training_rate(quick)
        loader1 = loader_rate(data_dir, quick, 1)
        loader0 = loader_rate(data_dir, quick, 0)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    results.update(training_samples_per_s=train, loader_samples_per_s_1_worker=loader1,
                   loader_samples_per_s_in_process=loader0, loader_ratio=loader1 / train,
                   loader_data=(str(data_dir.relative_to(ROOT)) if data_dir.is_relative_to(ROOT)
                                else "the shards this benchmark generated"))
    rows.append(["cpu-profile training samples/s (small CNN 64², batch 64, 2 threads)",
                 f"{train:,.0f}", "—"])
    rows.append(["loader samples/s, 1 worker, labels + augmentation", f"{loader1:,.0f}",
                 f"≥ {3 * train:,.0f} (3×)"])
    rows.append(["loader samples/s, in process", f"{loader0:,.0f}", "—"])
    rows.append(["  loader (1 worker) / training", f"{loader1 / train:.1f}×", "≥ 3×"])
    print(f"data speed ({CORE} for render and generation; loader and training unpinned)")
    common.print_table(["quantity", "measured", "target"], rows)
    common.write_json(args.json, results)


if __name__ == "__main__":
    main()
