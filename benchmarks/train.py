"""Training speed: samples/s per backbone and image size, model-only (synthetic batches) and
through the real loader (target: loader ≥ 95 % of model-only).

    python benchmarks/train.py [--quick] [--json PATH]

Torch uses 2 threads (both cores), batch 64 (16 for ResNet-50), the rmp head, Adam. "Real
loader" reads the expert's shards (round 0, the data every training run starts from; earlier
runs' DAgger rounds are left out) of the matching image size with augmentation and expert
labels — data/cpu for 64 x 64 when present, otherwise (and for other sizes) a few episodes
generated into a temporary directory first — in two ways: in the training process
(``num_workers=0``, the cpu profile's setting on 2 cores) and in one worker process
(``num_workers=1``, which on 2 cores competes with torch's two threads). The target applies to
the cpu profile's setting. The shards are read once before measuring when they fit in half the
available memory, as they are from the second epoch of a training run on (page-cache misses
made the first epoch's reads ~2x slower here). Rates on this VM drift by several per cent
within a minute, so model-only and loader runs alternate and their medians are compared; the
loader's own time per batch, measured alone, gives the ratio it allows ("bound").
"""

from __future__ import annotations

import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import common
import torch
from omegaconf import open_dict

from neural_rmp.config import compose
from neural_rmp.models.network import NavigationNet

ROOT = Path(__file__).resolve().parents[1]
FULL = (("small_cnn", 64, 64), ("resnet18", 64, 64), ("small_cnn", 128, 64),
        ("resnet50", 224, 16))
QUICK = (("small_cnn", 64, 64), ("resnet18", 64, 64))
ROUNDS = 9  # alternating model-only / real-loader measurements per row (medians compared)
# batches per row and kind in a full run: ~2 s per measurement (the 64² small CNN is the
# cheapest model, where the loader matters most and the rates are noisiest)
BATCHES = {("small_cnn", 64): 180, ("resnet18", 64): 63, ("small_cnn", 128): 63,
           ("resnet50", 224): 18}


def synthetic(size: int, b: int) -> dict[str, torch.Tensor]:
    return {"image": torch.randint(0, 255, (b, 3, size, size), dtype=torch.uint8),
            "waypoint": torch.randn(b, 2), "local_velocity": torch.randn(b, 2),
            "yaw_rate": torch.randn(b), "rmp": torch.randn(b, 12, 5)}


def make_step(net: NavigationNet):
    optimiser = torch.optim.Adam(net.parameters(), 3e-4)

    def step(batch):
        loss = (net(batch) - batch["rmp"]).square().sum(dim=(1, 2)).mean()
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()

    return step


def timed(step, batches, count: int) -> float:
    start = time.perf_counter()
    n = 0
    for _ in range(count):
        batch = next(batches)
        step(batch)
        n += len(batch["image"])
    return n / (time.perf_counter() - start)


def data_for(size: int, scratch: Path) -> Path:
    if size == 64 and (ROOT / "data" / "cpu" / "manifest.json").exists():
        return ROOT / "data" / "cpu"
    from neural_rmp.data.generate import generate

    directory = scratch / f"data{size}"
    generate(compose("generate", ["data=tiny", f"data.dir={directory}",
                                  f"data.camera.width={size}", f"data.camera.height={size}"]))
    return directory


def available_memory() -> int:
    """Bytes the kernel could give without swapping (MemAvailable: free + reclaimable cache)."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")


def warm_page_cache(files: list[Path]) -> bool:
    """Read the shards once (the OS keeps them cached) when they fit in half the available
    memory."""
    total = sum(f.stat().st_size for f in files)
    if total > available_memory() / 2:
        return False
    for f in files:
        with f.open("rb") as handle:
            while handle.read(16 << 20):
                pass
    return True


def expert_shards(directory: Path) -> list[Path]:
    """The expert's shards (round 0): what a training run reads from its first epoch on."""
    from neural_rmp.data.shards import read_manifest

    return [directory / r.file for r in read_manifest(directory).values() if r.round == 0]


def loader(directory: Path, b: int, workers: int):
    from torch.utils.data import DataLoader, RandomSampler

    from neural_rmp.data.dataset import collate, dataset_from_config

    cfg = compose("train", [f"data.dir={directory}"])
    with open_dict(cfg):
        cfg.output_dir = "/tmp/unused"
    dataset = dataset_from_config(cfg, augment=True, rounds=[0])
    sampler = RandomSampler(dataset, replacement=True, num_samples=10**9)
    extra = {"persistent_workers": True, "prefetch_factor": 4} if workers else {}
    return iter(DataLoader(dataset, batch_size=b, sampler=sampler, num_workers=workers,
                           collate_fn=collate, **extra))


def loader_alone_ms(batches, count: int) -> float:
    """Median ms per batch of the loader by itself (no training step)."""
    times = []
    for _ in range(count):
        start = time.perf_counter()
        next(batches)
        times.append(1e3 * (time.perf_counter() - start))
    return statistics.median(times)


def bound(model_only: float, b: int, loader_ms: float) -> float:
    """The ratio an in-process loader of ``loader_ms`` per batch allows: step / (step + load)."""
    step_ms = 1e3 * b / model_only
    return step_ms / (step_ms + loader_ms)


def main() -> None:
    args = common.parser(__doc__.splitlines()[0]).parse_args()
    torch.set_num_threads(2)
    profile_workers = int(compose("train", ["experiment=cpu"]).data.loader.num_workers)
    rows, measured = [], []
    scratch = Path(tempfile.mkdtemp(prefix="neural_rmp_bench_train_"))
    try:
        for backbone, size, b in (QUICK if args.quick else FULL):
            torch.manual_seed(0)
            net = NavigationNet("rmp", backbone)
            step = make_step(net)
            fixed = synthetic(size, b)
            count = ((5 if backbone == "resnet50" else 10) if args.quick else
                     BATCHES[(backbone, size)])

            def repeat(batch=fixed):
                while True:
                    yield batch

            timed(step, repeat(), 2)  # warm-up
            directory = data_for(size, scratch)
            loaders = {w: loader(directory, b, w) for w in (0, 1)}
            cached = warm_page_cache(expert_shards(directory))
            for real in loaders.values():
                timed(step, real, 10)  # warm-up: worker started, shards opened, caches
            # alternate the measurements (rates on this VM drift by tens of per cent over a
            # minute) and compare medians
            per_round = max(count // ROUNDS, 1)
            rounds = [(timed(step, repeat(), per_round),
                       *(timed(step, loaders[w], per_round) for w in (0, 1)))
                      for _ in range(ROUNDS)]
            model_only = statistics.median(r[0] for r in rounds)
            in_process = statistics.median(r[1] for r in rounds)
            alone = loader_alone_ms(loaders[0], 20)
            worker = statistics.median(r[2] for r in rounds)
            through = in_process if profile_workers == 0 else worker
            measured.append({"backbone": backbone, "image": size, "batch": b,
                             "model_only_samples_per_s": model_only,
                             "loader_in_process_samples_per_s": in_process,
                             "loader_1_worker_samples_per_s": worker,
                             "profile_num_workers": profile_workers,
                             "page_cache_warmed": cached,
                             "ratio": through / model_only,
                             "ratio_in_process": in_process / model_only,
                             "ratio_1_worker": worker / model_only,
                             "loader_alone_ms_per_batch": alone,
                             "ratio_bound_in_process": bound(model_only, b, alone)})
            rows.append([backbone, f"{size}²", b, f"{model_only:,.1f}", f"{in_process:,.1f}",
                         f"{in_process / model_only:.1%}", f"{worker:,.1f}",
                         f"{worker / model_only:.1%}", f"{alone:.1f}",
                         f"{bound(model_only, b, alone):.1%}", "≥ 95 %"])
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    print(f"training samples/s (rmp head, Adam, 2 threads; the cpu profile loads with "
          f"num_workers={profile_workers})")
    common.print_table(["backbone", "image", "batch", "model-only", "in process", "ratio",
                        "1 worker", "ratio", "loader ms", "bound", "target"], rows)
    print("loader ms: the in-process loader alone, per batch; bound: the ratio it allows, "
          "step / (step + loader)")
    common.write_json(args.json, {"command": common.command_line(), "env": common.environment(),
                                  "rows": measured})


if __name__ == "__main__":
    main()
