"""The pipeline's speed work: parallel generation writes the same bytes, DAgger and the driving
check over processes match one process, the training profile's phases, the precision switch and
the validation sample."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from neural_rmp.config import ConfigError, compose
from neural_rmp.data.generate import ensure_shards, generate
from neural_rmp.data.shards import read_manifest
from neural_rmp.training.dagger import check_dagger, collect_round
from neural_rmp.training.driving import ClosedLoopCallback
from neural_rmp.training.precision import choose_precision
from neural_rmp.training.profile import phase_seconds
from neural_rmp.training.run import train
from tests.test_data import tiny
from tests.test_train import smoke_cfg


def assert_same_bytes(a: Path, b: Path) -> None:
    left, right = read_manifest(a), read_manifest(b)
    assert sorted(left) == sorted(right) and left
    for name, record in left.items():
        assert record.sha256 == right[name].sha256, name
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_parallel_generation_writes_the_same_bytes_as_one_process(tmp_path):
    spaces = "data.spaces=[home_01,office_01,hall_01]"
    generate(tiny(tmp_path / "one", spaces, "data.n_jobs=1"))
    generate(tiny(tmp_path / "two", spaces, "data.n_jobs=2"))
    assert_same_bytes(tmp_path / "one", tmp_path / "two")
    # train.py's prepare step: every (worker, space) pair in one pool
    split = ("data.spaces=[home_01,office_01]", "data.workers=2", "data.episodes_per_space=4")
    assert len(ensure_shards(tiny(tmp_path / "serial", *split, "data.n_jobs=1"))) == 4
    assert len(ensure_shards(tiny(tmp_path / "pool", *split, "data.n_jobs=2"))) == 4
    assert_same_bytes(tmp_path / "serial", tmp_path / "pool")


def test_phase_seconds_sum_each_phase_and_leave_the_rest_as_other():
    durations = {"run_training_batch": [1.0, 2.0], "[Strategy]DDPStrategy.validation_step": [0.5],
                 "[_EvaluationLoop].val_next": [0.25], "save_checkpoint": [0.1, 0.1],
                 "[LightningModule]NavigationModule.setup": [0.3],
                 "[LightningModule]NavigationModule.on_fit_start": [9.0],  # not a phase
                 "dagger_collection": [4.0]}
    phases = phase_seconds(durations, wall=10.0)
    assert phases["optimiser steps"] == 3.0 and phases["validation"] == 0.75
    assert phases["checkpointing"] == pytest.approx(0.2)
    assert phases["normalisation statistics"] == 0.3 and phases["DAgger collection"] == 4.0
    assert phases["data loading"] == 0.0
    assert phases["other"] == pytest.approx(10.0 - 8.25)
    assert phase_seconds(durations, wall=1.0)["other"] == 0.0


def test_dagger_round_and_driving_check_over_processes_match_one_process(tmp_path, base_data):
    """Two spaces over two processes (each worker rebuilds the network from the run config and
    a weights-only snapshot) write the same DAgger shards and drive the same outcomes as the
    training process, at the workers' one torch thread."""
    cfg = smoke_cfg(tmp_path, base_data, "dagger=off", "trainer.max_epochs=1")
    _, objects = train(cfg)
    net = objects["module"].net.train()
    run_cfg = OmegaConf.create(objects["module"].run_config)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        dirs = {}
        for jobs in (1, 2):
            part = run_cfg.copy()
            part.data.dir = str(tmp_path / f"dagger_{jobs}")
            shutil.copytree(base_data, part.data.dir)
            params = check_dagger(OmegaConf.merge(part.dagger, {
                "enabled": True, "spaces": ["home_01", "office_01"], "episodes_per_space": 2,
                "cars": 2, "max_steps": 60, "min_steps": 5, "n_jobs": jobs}))
            records = collect_round(part, params, net, 1)
            assert [space for space, _ in records] == ["home_01", "office_01"]
            dirs[jobs] = Path(part.data.dir)
        names = [r.file for r in read_manifest(dirs[1]).values() if r.round == 1]
        assert len(names) == 2
        for name in names:
            assert (dirs[1] / name).read_bytes() == (dirs[2] / name).read_bytes()
        driven = [ClosedLoopCallback(spaces=["home_01", "office_01"], episodes_per_space=2,
                                     max_steps=40, n_jobs=jobs).drive(run_cfg, net)
                  for jobs in (1, 2)]
    finally:
        torch.set_num_threads(threads)
    assert driven[0] == driven[1] and driven[0]["episodes"] == 4
    assert net.training  # collection and driving put the network back in training mode
    with pytest.raises(ConfigError, match="n_jobs must be auto or an integer"):
        ClosedLoopCallback(n_jobs=0)
    with pytest.raises(ConfigError, match=r"dagger\.n_jobs must be auto or an integer"):
        check_dagger(OmegaConf.merge(run_cfg.dagger, {"n_jobs": "all"}))


def test_precision_bf16_trains_and_auto_picks_the_faster_probe(tmp_path, base_data):
    metrics, objects = train(smoke_cfg(tmp_path, base_data, "model.module.precision=bf16",
                                       "dagger=off", "trainer.max_epochs=1", name="bf16"))
    assert objects["trainer"].precision == "bf16-mixed" and metrics["bf16"] == 1.0
    assert np.isfinite(metrics["val/loss"])
    metrics, objects = train(smoke_cfg(tmp_path, base_data, "model.module.precision=auto",
                                       "dagger=off", "trainer.max_epochs=1", name="auto"))
    fp32, bf16 = metrics["precision_probe_fp32_ms"], metrics["precision_probe_bf16_ms"]
    assert fp32 > 0 and bf16 > 0
    assert metrics["bf16"] == float(bf16 < fp32)
    assert objects["trainer"].precision == ("bf16-mixed" if bf16 < fp32 else "32-true")
    with pytest.raises(ConfigError, match=r"model\.module\.precision must be one of"):
        train(smoke_cfg(tmp_path, base_data, "model.module.precision=fp16", name="bad"))
    net = objects["module"].net
    # fp32 (the default) and auto on an accelerator keep the trainer's own precision
    assert choose_precision(compose("train", ["trainer=gpu"]), net) is None
    assert choose_precision(compose("train", ["trainer=gpu", "model.module.precision=auto"]),
                            net) is None
    assert choose_precision(compose("train", ["trainer=gpu", "model.module.precision=bf16"]),
                            net).lightning == "bf16-mixed"


def test_validation_frames_are_a_fixed_sample_and_leave_training_alone(tmp_path, base_data):
    from neural_rmp.data.datamodule import ShardDataModule, validation_sample

    pool = np.arange(0, 1000, 3)
    picked = validation_sample(pool, 50, seed=0)
    assert len(picked) == 50 and np.isin(picked, pool).all() and (np.diff(picked) > 0).all()
    assert np.array_equal(picked, validation_sample(pool, 50, seed=0))
    assert picked.min() < 200 and picked.max() > 800  # spread over the whole pool
    assert np.array_equal(validation_sample(pool, None, 0), pool)
    modules = {}
    for frames in ("null", "5"):
        cfg = smoke_cfg(tmp_path, base_data, f"data.loader.val_frames={frames}")
        modules[frames] = ShardDataModule(cfg)
        modules[frames].setup("fit")
    full, few = modules["null"], modules["5"]
    assert np.array_equal(full.expert_indices, few.expert_indices)
    assert len(few.val_indices) == 5 and np.isin(few.val_indices, full.val_indices).all()
