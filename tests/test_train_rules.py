"""Training rules: the learning-rate schedules' shapes, DAgger kept out of the reporting spaces,
and DAgger's failure weight."""

from __future__ import annotations

import hashlib
from dataclasses import replace
from pathlib import Path

import h5py
import lightning as L
import numpy as np
import pytest

from neural_rmp.config import ConfigError, compose
from neural_rmp.data.datamodule import EpochSampler, ShardDataModule
from neural_rmp.data.shards import add_to_manifest, read_manifest
from neural_rmp.training.dagger import check_dagger
from neural_rmp.training.run import train
from tests.test_train import smoke_cfg


class StepRates(L.Callback):
    """The optimiser's learning rate at every training step."""

    def __init__(self) -> None:
        self.rates: list[float] = []

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx) -> None:
        self.rates.append(trainer.optimizers[0].param_groups[0]["lr"])


@pytest.mark.parametrize("schedule", ["step", "onecycle", "cosine"])
def test_learning_rate_schedules_follow_their_shapes(tmp_path, base_data, schedule):
    rates = StepRates()
    train(smoke_cfg(tmp_path, base_data, f"model.module.schedule={schedule}",
                    "model.module.lr=1e-3", "model.module.warmup=0.25",
                    "trainer.limit_train_batches=8", "trainer.max_epochs=2",
                    "dagger.enabled=false", name=schedule), extra_callbacks=[rates])
    lr = np.array(rates.rates)
    assert len(lr) == 16
    if schedule == "step":  # constant within an epoch, times gamma at the next
        np.testing.assert_allclose(lr, [1e-3] * 8 + [0.7e-3] * 8)
    elif schedule == "onecycle":  # up from lr/25 to the peak at a quarter, then down
        assert lr[0] == pytest.approx(1e-3 / 25)
        assert int(np.argmax(lr)) in (3, 4) and lr.max() == pytest.approx(1e-3, rel=0.05)
        assert (np.diff(lr[:4]) > 0).all() and (np.diff(lr[4:]) < 0).all()
        assert lr[-1] < 0.05e-3
    else:  # from lr falling every step, toward lr/1000 at the end
        assert lr[0] == pytest.approx(1e-3) and (np.diff(lr) < 0).all()
        assert lr[-1] < 0.02e-3
    with pytest.raises(Exception, match="schedule must be one of step, onecycle, cosine"):
        train(smoke_cfg(tmp_path, base_data, "model.module.schedule=linear", name="bad"))


@pytest.mark.parametrize("spaces", ["holdout", "drawn", "[home_01,slam_office_h1_05]"])
def test_dagger_in_a_reporting_space_is_refused_before_training(tmp_path, spaces):
    (tmp_path / "no_data").mkdir()
    cfg = smoke_cfg(tmp_path, tmp_path / "no_data", "dagger.enabled=true",
                    f"dagger.spaces={spaces}", name="held")
    with pytest.raises(ConfigError, match=r"dagger\.spaces: .* are for reporting only"):
        train(cfg)
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").rglob("*.ckpt"))


class OneRoundPlan:
    """An epoch plan with one DAgger round (run ``r``) at half the epoch's samples."""

    run = "r"

    def __init__(self, failure_weight: int) -> None:
        self.failure_weight = failure_weight

    def rounds(self, directory, epoch: int) -> list[int]:
        return [1]

    def share(self, epoch: int) -> float:
        return 0.5

    def before_epoch(self, epoch: int, trainer) -> None:
        pass


def as_dagger_round_with_one_stuck_episode(directory: Path) -> tuple[str, int]:
    """The directory's first shard becomes round 1 of run ``r`` whose first episode got stuck
    and every other reached its goal; (its name, the stuck episode's frame count)."""
    manifest = read_manifest(directory)
    name, record = sorted(manifest.items())[0]
    with h5py.File(directory / name, "r+") as f:
        outcomes = np.full(f["episodes/outcome"].shape, b"reached", dtype="S16")
        outcomes[0] = b"stuck"
        f["episodes/outcome"][...] = outcomes
        stuck_frames = int((f["episode"][()] == f["episodes/id"][0]).sum())
    content = (directory / name).read_bytes()
    add_to_manifest(directory, replace(record, round=1, run="r", bytes=len(content),
                                       sha256=hashlib.sha256(content).hexdigest()))
    return name, stuck_frames


@pytest.mark.parametrize("weight", [1, 4])
def test_failure_weight_draws_a_failed_episodes_dagger_frames_that_many_times_as_often(
        tmp_path, base_data, weight):
    cfg = smoke_cfg(tmp_path, base_data)
    name, stuck_frames = as_dagger_round_with_one_stuck_episode(Path(cfg.data.dir))
    module = ShardDataModule(cfg, plan=OneRoundPlan(weight))
    module.setup("fit")
    dagger = module.dagger_indices
    shard = next(k for k, path in enumerate(module.train_set.files) if path.name == name)
    first = module.train_set.offsets[shard]
    assert np.array_equal(dagger, np.arange(first, module.train_set.offsets[shard + 1]))
    with h5py.File(module.train_set.files[shard], "r") as f:
        stuck = f["episode"][()] == f["episodes/id"][0]
    assert stuck.sum() == stuck_frames > 0 and (~stuck).sum() > 0
    # the pool holds each stuck frame `weight` times and every other frame once
    counts = np.bincount(module.dagger_pool - first, minlength=len(dagger))
    assert np.array_equal(counts, np.where(stuck, weight, 1))
    # an epoch's DAgger draws follow the pool: stuck frames `weight` times as often per frame
    sampler = EpochSampler(module.expert_indices, module.dagger_pool, 40_000, 0.5, 0, 1)
    drawn = np.bincount(np.asarray(sampler.indices) - first, minlength=len(dagger))[:len(dagger)]
    ratio = drawn[stuck].mean() / drawn[~stuck].mean()
    assert ratio == pytest.approx(weight, rel=0.05)


def test_failure_weight_is_a_whole_number_of_draws():
    with pytest.raises(ConfigError, match=r"dagger\.failure_weight"):
        check_dagger(compose("train", ["dagger.failure_weight=0"]).dagger)
