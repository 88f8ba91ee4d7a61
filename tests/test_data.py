"""Expert shards: generation, manifest, atomicity, dataset, augmentation and labels."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
import torch
from torch.utils.data import DataLoader

from neural_rmp.config import ConfigError, compose
from neural_rmp.data.augment import AugmentParams
from neural_rmp.data.dataset import ShardDataset, collate, dataset_from_config
from neural_rmp.data.generate import ensure_shards, generate
from neural_rmp.data.shards import (
    FRAME_DATASETS,
    MANIFEST,
    ShardError,
    ShardWriter,
    check_shard,
    read_manifest,
    shard_name,
)
from neural_rmp.geometry2d import beam_end_points
from neural_rmp.rmp import Expert
from neural_rmp.rmp.packed import pack_rmp, unpack_rmp

ROOT = Path(__file__).resolve().parents[1]
ARRAYS = (*FRAME_DATASETS, "episodes/start", "episodes/goal", "episodes/frames", "laser/angles")


def tiny(directory: Path, *more: str):
    return compose("generate", ["data=tiny", f"data.dir={directory}", *more])


@pytest.fixture(scope="module")
def shards(tmp_path_factory) -> Path:
    directory = tmp_path_factory.mktemp("tiny")
    generate(tiny(directory))
    return directory


@pytest.fixture(scope="module")
def expert() -> Expert:
    return Expert.from_config(compose("generate", ["data=tiny"]))


def arrays(path: Path) -> dict[str, np.ndarray]:
    with h5py.File(path, "r") as f:
        return {name: f[name][()] for name in ARRAYS}


def assert_same_shards(a: Path, b: Path) -> None:
    names = sorted(read_manifest(a))
    assert names == sorted(read_manifest(b)) and names
    for name in names:
        left, right = arrays(a / name), arrays(b / name)
        for key in ARRAYS:
            np.testing.assert_array_equal(left[key], right[key], err_msg=f"{name}:{key}")


def test_generation_writes_complete_shards_and_manifest(shards):
    manifest = read_manifest(shards)
    assert sorted(manifest) == [shard_name("home_01", 0, 0, 1), shard_name("office_01", 0, 0, 1)]
    for name, record in manifest.items():
        path = shards / name
        assert check_shard(path, record, "checksum") == record.frames > 0
        with h5py.File(path, "r") as f:
            assert f["images"].dtype == np.uint8 and f["images"].shape[1:] == (64, 64, 3)
            assert f["images"].chunks == (1, 64, 64, 3)
            assert f["extra_obstacles"].shape[1:] == (25, 2)  # default expert: rear beams
            frames = f["episodes/frames"][()]
            assert frames.sum() == record.frames and (frames >= 10).all()  # min_steps
            assert f.attrs["space"] == record.space and "expert:" in f.attrs["config"]
            # episode ids and steps index the frames
            np.testing.assert_array_equal(np.bincount(f["episode"][()]), frames)
            assert (f["step"][f["episodes/first"][()]] == 0).all()
    assert not list(shards.glob(".*.tmp"))


@pytest.mark.parametrize("extra", [2, 0])  # 0: an expert without rear points
def test_round_trip_of_the_writer(tmp_path, rng, extra):
    path = tmp_path / "one.h5"
    writer = ShardWriter(path, (16, 16, 3), 5, extra, "lzf")
    episodes = []
    for length in (3, 7):
        frames = {"images": rng.integers(0, 256, (length, 16, 16, 3), dtype=np.uint8),
                  "extra_obstacles": rng.normal(size=(length, extra, 2)),
                  "extra_valid": rng.random((length, extra)) < 0.5}
        for name, shape in (("scan", (5,)), ("waypoint", (2,)), ("path_waypoint", (2,)),
                            ("speed", ()), ("steering", ()), ("yaw_rate", ()),
                            ("local_velocity", (2,)), ("pose", (3,)), ("controls", (2,))):
            frames[name] = rng.normal(size=(length, *shape))
        writer.append_episode(frames, (1.0, 2.0, 0.5), (3.0, 4.0), "reached")
        episodes.append(frames)
    writer.close({"seed": 3}, np.linspace(-1, 1, 5), (0.1, 0.0))
    assert check_shard(path) == 10
    with h5py.File(path, "r") as f:
        for name in episodes[0]:
            np.testing.assert_array_equal(f[name][()], np.concatenate([e[name] for e in episodes]))
        np.testing.assert_array_equal(f["episode"][()], [0] * 3 + [1] * 7)
        np.testing.assert_array_equal(f["episodes/first"][()], [0, 3])
        assert f.attrs["seed"] == 3 and f.attrs["frames"] == 10
    with h5py.File(path, "r+") as f:  # the outcomes DAgger's failure weight reads
        del f["episodes/outcome"]
    with pytest.raises(ShardError, match=r"'episodes/outcome' .* is missing"):
        check_shard(path)


def test_same_seed_same_arrays_and_rerun_skips(shards, tmp_path):
    results = generate(tiny(tmp_path))
    assert all(record is not None for _, record in results)
    assert_same_shards(shards, tmp_path)
    assert all(record is None for _, record in generate(tiny(tmp_path)))  # complete: skipped
    other = tmp_path / "seed1"
    generate(tiny(other, "data.seed=1", "data.spaces=[home_01]"))
    name = shard_name("home_01", 0, 0, 1)
    assert not np.array_equal(arrays(other / name)["pose"][:5], arrays(shards / name)["pose"][:5])


def test_labels_at_load_time_equal_the_experts_decisions(shards, expert):
    dataset = ShardDataset(shards, expert)
    batch = dataset.batch(np.arange(len(dataset)), augment=False)
    stored = np.concatenate([h5py.File(p, "r")["controls"][()] for p in dataset.files])
    np.testing.assert_array_equal(batch["controls"], stored)  # bit for bit
    np.testing.assert_array_equal(batch["depth"], batch["scan"])
    assert batch["rmp"].shape == (len(dataset), 12, 5)


def test_augmented_labels_equal_the_expert_on_the_augmented_state(shards, expert):
    params = AugmentParams(velocity_probability=1.0, waypoint_probability=1.0,
                           image_probability=1.0)
    dataset = ShardDataset(shards, expert, params, seed=5)
    index = np.arange(0, len(dataset), 7)
    raw = dataset.read(index)
    batch = dataset.batch(index)
    # the augmentation changed the state: speeds scaled and rotated, waypoints rotated
    assert not np.allclose(batch["local_velocity"], raw["local_velocity"])
    assert np.all(np.hypot(*batch["local_velocity"].T) <= 2 * np.hypot(*raw["local_velocity"].T)
                  + 1e-12)
    np.testing.assert_allclose(np.hypot(*batch["waypoint"].T), np.hypot(*raw["waypoint"].T))
    assert not np.allclose(batch["waypoint"], raw["waypoint"])
    assert not np.array_equal(batch["images"], raw["images"])
    # independent recomputation of the labels from the augmented state
    with h5py.File(dataset.files[0], "r") as f:
        angles, mount = f["laser/angles"][()], f["laser"].attrs["mount"]
    scan_points = np.stack((mount[0] + batch["scan"] * np.cos(angles),
                            mount[1] + batch["scan"] * np.sin(angles)), -1)
    obstacles = np.concatenate((scan_points, raw["extra_obstacles"]), axis=1)
    out = expert.solve(batch["steering"], batch["yaw_rate"], batch["local_velocity"], obstacles,
                       batch["waypoint"])
    np.testing.assert_allclose(batch["controls"], out.controls, rtol=0, atol=1e-12)
    np.testing.assert_allclose(batch["rmp"], pack_rmp(out.accel, out.metric), rtol=0, atol=1e-12)
    # the same (seed, epoch, index) gives the same sample in any batch
    again = dataset.batch(index[::-1])
    np.testing.assert_array_equal(again["controls"][::-1], batch["controls"])
    dataset.set_epoch(1)
    assert not np.allclose(dataset.batch(index)["controls"], batch["controls"])


def test_rmp_packing_round_trip(rng):
    accel = rng.normal(size=(4, 12, 2))
    m = rng.normal(size=(4, 12, 2, 2))
    metric = m + np.swapaxes(m, -1, -2)
    a, back = unpack_rmp(pack_rmp(accel, metric))
    np.testing.assert_array_equal(a, accel)
    np.testing.assert_array_equal(back, metric)


def test_a_scan_only_expert_labels_without_the_recorded_rear_points(shards):
    """Data recorded by the default expert (rear points from the map), labelled by an expert
    with rear_sensing=none: the labels are that expert's decisions on the scan alone."""
    scan_only = Expert.from_config(compose("generate", ["data=tiny",
                                                        "expert.rear_sensing=none"]))
    dataset = ShardDataset(shards, scan_only)
    assert "extra_obstacles" not in dataset.read([0, 1])
    batch = dataset.batch(np.arange(len(dataset)), augment=False)
    raw = dataset.read(np.arange(len(dataset)))
    full = ShardDataset(shards, Expert.from_config(compose("generate", ["data=tiny"])))
    assert full.read([0])["extra_obstacles"].shape[1] > 0  # the shards do hold rear points
    points = beam_end_points(raw["scan"], np.cos(dataset.labeller.angles),
                             np.sin(dataset.labeller.angles), dataset.labeller.mount)
    own = scan_only.solve(raw["steering"], raw["yaw_rate"], raw["local_velocity"], points,
                          raw["waypoint"])
    np.testing.assert_array_equal(batch["controls"], own.controls)
    assert not np.allclose(batch["controls"], full.batch(np.arange(len(dataset)),
                                                         augment=False)["controls"])


def test_generation_with_the_reference_expert_stores_no_rear_points(tmp_path):
    generate(tiny(tmp_path, "expert=reference", "data.spaces=[home_01]",
                  "data.episodes_per_space=2", "data.cars=2", "data.max_steps=60"))
    [shard] = list(tmp_path.glob("*.h5"))
    with h5py.File(shard, "r") as f:
        assert f["extra_obstacles"].shape[1:] == (0, 2) and f["scan"].shape[0] > 0
    expert = Expert.from_config(compose("generate", ["data=tiny", "expert=reference"]))
    batch = ShardDataset(tmp_path, expert).batch([0, 1], augment=False)
    assert np.isfinite(batch["rmp"]).all()


def test_shards_with_and_without_rear_points_read_together(shards, tmp_path, expert):
    """A scan-only learner's DAgger rounds next to the default expert's data: the default
    expert reads both, the rounds without rear points padded with invalid points."""
    mixed = tmp_path / "mixed"
    shutil.copytree(shards, mixed)
    generate(tiny(mixed, "expert=reference", "data.spaces=[hall_01]",
                  "data.episodes_per_space=2", "data.cars=2", "data.max_steps=60"))
    alone = tmp_path / "alone"
    generate(tiny(alone, "expert=reference", "data.spaces=[hall_01]",
                  "data.episodes_per_space=2", "data.cars=2", "data.max_steps=60"))
    dataset = ShardDataset(mixed, expert)
    assert len(dataset) == len(ShardDataset(shards, expert)) + len(ShardDataset(alone, expert))
    k = next(i for i, f in enumerate(dataset.files) if f.name.startswith("hall_01"))
    rows = np.arange(dataset.offsets[k], dataset.offsets[k + 1])
    raw = dataset.read(rows)
    assert raw["extra_obstacles"].shape[1] == dataset.extra_points > 0
    assert not raw["extra_valid"].any()  # padded: no rear points
    own = ShardDataset(alone, expert).batch(np.arange(len(rows)), augment=False)
    np.testing.assert_array_equal(dataset.batch(rows, augment=False)["controls"],
                                  own["controls"])


def test_cached_and_uncached_reads_are_the_same_frames(shards, expert, rng):
    cached = ShardDataset(shards, expert)
    uncached = ShardDataset(shards, expert, cache_mb=0)
    assert cached.cache_small and not uncached.cache_small
    indices = rng.integers(0, len(cached), 200)  # repeats, all shards, any order
    a, b = cached.read(indices), uncached.read(indices)
    assert a.keys() == b.keys()
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    with h5py.File(cached.files[-1], "r") as f:  # and they are the stored frames
        last = len(cached) - 1
        local = last - int(cached.offsets[-2])
        one = cached.read([last])
        for name in a:
            np.testing.assert_array_equal(one[name][0], f[name][local], err_msg=name)
    shard = np.searchsorted(cached.offsets, indices, side="right") - 1
    for k in [*np.flatnonzero(shard != shard[0])[:5].tolist(), 0]:  # images of mixed shards
        with h5py.File(cached.files[shard[k]], "r") as f:
            stored = f["images"][indices[k] - cached.offsets[shard[k]]]
        np.testing.assert_array_equal(a["images"][k], stored)


def test_two_worker_loader_matches_single_process(shards, expert):
    dataset = ShardDataset(shards, expert, AugmentParams(), seed=2)
    single = list(DataLoader(dataset, batch_size=16, num_workers=0))
    multi = list(DataLoader(dataset, batch_size=16, num_workers=2, collate_fn=collate))
    assert len(single) == len(multi) == int(np.ceil(len(dataset) / 16))
    for a, b in zip(single, multi, strict=True):
        assert a.keys() == b.keys()
        assert a["image"].dtype == torch.uint8 and a["image"].shape[1:] == (3, 64, 64)
        for key in a:
            assert torch.equal(a[key], b[key]), key


def test_truncated_and_corrupt_shards_are_named(shards, tmp_path, expert):
    copy = tmp_path / "copy"
    shutil.copytree(shards, copy)
    victim = sorted(read_manifest(copy))[0]
    path = copy / victim
    size = path.stat().st_size
    with open(path, "r+b") as f:
        f.truncate(size // 2)
    with pytest.raises(ShardError, match=victim):
        ShardDataset(copy, expert)
    with pytest.warns(UserWarning, match=victim):
        partial = ShardDataset(copy, expert, on_corrupt="skip")
    assert len(partial.files) == 1 and partial.skipped[0][0] == path
    # same size, flipped bytes: only the checksum notices
    shutil.copy(shards / victim, path)
    with open(path, "r+b") as f:
        f.seek(size // 2)
        chunk = f.read(64)
        f.seek(size // 2)
        f.write(bytes(255 - b for b in chunk))
    ShardDataset(copy, expert)  # size matches
    with pytest.raises(ShardError, match="checksum"):
        ShardDataset(copy, expert, verify="checksum")
    (copy / MANIFEST).write_text("{not json")
    with pytest.raises(ShardError, match="manifest"):
        ShardDataset(copy, expert)
    with pytest.raises(ShardError, match="no complete shards"):
        ShardDataset(tmp_path / "empty", expert)


def test_slam_maps_of_train_spaces_make_training_data_and_holdout_maps_do_not(tmp_path):
    generate(tiny(tmp_path, "data.spaces=[slam_home_01_10]", "data.episodes_per_space=2",
                  "data.cars=2", "data.max_steps=60"))
    [shard] = list(tmp_path.glob("*.h5"))
    assert check_shard(shard) > 0
    with h5py.File(shard, "r") as f:
        assert f["images"].shape[0] > 0 and np.isfinite(f["scan"][:]).all()
    for held in ("slam_home_h1_10", "home_h1", "lab_n1"):
        with pytest.raises(ConfigError, match="reporting only"):
            generate(tiny(tmp_path / held, f"data.spaces=[{held}]"))


def test_bad_generation_config_is_one_clear_error(tmp_path):
    with pytest.raises(ConfigError, match=r"data\.worker"):
        generate(tiny(tmp_path, "data.worker=2"))
    with pytest.raises(ConfigError, match=r"data\.compression"):
        generate(tiny(tmp_path, "data.compression=zip"))
    with pytest.raises(ConfigError, match=r"data\.camera"):
        generate(tiny(tmp_path, "data.camera.width=4"))


def run_generate(*args: str) -> subprocess.Popen:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen([sys.executable, "-m", "neural_rmp.data.generate", *args], cwd=ROOT,
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)


def test_sigkill_mid_shard_leaves_no_partial_shard_and_rerun_completes(tmp_path, shards):
    target = tmp_path / "killed"
    args = ("data=tiny", f"data.dir={target}", "data.n_jobs=1")  # one shard after the other
    process = run_generate(*args)
    deadline = time.monotonic() + 120
    second = shard_name("office_01", 0, 0, 1)
    while time.monotonic() < deadline and process.poll() is None:
        if list(target.glob(f".{second}.*.tmp")):  # the second shard is being written
            break
        time.sleep(0.01)
    assert process.poll() is None, process.stdout.read().decode()
    process.send_signal(signal.SIGKILL)
    process.wait()
    manifest = read_manifest(target)
    assert second not in manifest and list(target.glob(f".{second}.*.tmp"))
    assert list(manifest) == [shard_name("home_01", 0, 0, 1)]
    done = run_generate(*args)
    output = done.communicate(timeout=300)[0].decode()
    assert done.returncode == 0, output
    assert "complete already" in output
    assert not list(target.glob(".*.tmp"))
    assert_same_shards(shards, target)


def test_multirun_spreads_workers_and_ensure_completes(tmp_path):
    target = tmp_path / "workers"
    process = run_generate("-m", "data=tiny", f"data.dir={target}", "data.workers=2",
                           "data.worker=0,1", "data.spaces=[home_01]", "data.episodes_per_space=4",
                           f"hydra.sweep.dir={tmp_path / 'sweep'}")
    output = process.communicate(timeout=300)[0].decode()
    assert process.returncode == 0, output
    manifest = read_manifest(target)
    assert sorted(manifest) == [shard_name("home_01", 0, w, 2) for w in (0, 1)]
    assert sum(r.episodes + r.dropped_episodes for r in manifest.values()) == 4
    starts = [arrays(target / n)["episodes/start"] for n in sorted(manifest)]
    shared = {tuple(s) for s in starts[0]} & {tuple(s) for s in starts[1]}
    assert not shared  # disjoint shares of the sampled episodes
    cfg = tiny(target, "data.workers=2", "data.spaces=[home_01,office_01]",
               "data.episodes_per_space=4")
    complete = ensure_shards(cfg)
    assert len(complete) == 4
    dataset = dataset_from_config(cfg)
    assert len(dataset) == sum(r.frames for r in complete.values())
    summary = json.loads((target / MANIFEST).read_text())
    assert summary["format_version"] == 1


def test_inspect_prints_statistics_and_writes_the_grid(shards, tmp_path, capsys):
    from neural_rmp.data.inspect import main

    png = tmp_path / "grid.png"
    assert main([str(shards), "--png", str(png), "--samples", "4"]) == 0
    out = capsys.readouterr().out
    assert "home_01" in out and "rmp |accel|" in out and "total" in out
    assert png.stat().st_size > 10_000
    assert main([str(tmp_path / "nothing")]) == 2


@pytest.mark.parametrize("compression", [None, "lzf"])
def test_frame_reader_matches_h5py(tmp_path, rng, compression):
    from neural_rmp.data.frames import FrameReader

    path = tmp_path / "frames.h5"
    images = rng.integers(0, 256, (9, 8, 6, 3), dtype=np.uint8)
    with h5py.File(path, "w") as f:
        f.create_dataset("images", data=images, chunks=(1, 8, 6, 3), compression=compression)
    with h5py.File(path, "r") as f:
        reader = FrameReader(path, f["images"])
        assert (reader.fd is not None) == (compression is None)  # raw reads only when unfiltered
        frames = np.array([7, 0, 3, 3, 8])
        np.testing.assert_array_equal(reader.read(frames), images[frames])
        reader.close()
