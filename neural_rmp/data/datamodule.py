"""The Lightning DataModule: expert shards (+ DAgger shards), an episode-level validation split,
and an epoch sampler that mixes DAgger samples in at the scheduled share.

An epoch draws ``samples_per_epoch`` frames (null: as many as the expert training frames):
a share ``dagger_share(epoch)`` from DAgger rounds (≥ 1), the rest from the expert's round 0,
each without replacement while it lasts; with the plan's ``failure_weight`` w > 1 a DAgger frame
of an episode that ended stuck or in a collision is in the DAgger pool w times. The draw
depends only on (seed, epoch), and each rank of a DDP run takes every world-size-th sample, so
resumed and distributed runs see the same data. The shards are re-read every epoch
(``reload_dataloaders_every_n_epochs=1``), which is how new DAgger shards join training.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from contextlib import AbstractContextManager, nullcontext
from pathlib import Path
from typing import Protocol

import lightning as L
import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset, Sampler

from neural_rmp.data.dataset import SampleList, ShardDataset, collate, dataset_from_config
from neural_rmp.data.shards import read_manifest
from neural_rmp.sim.maps.generator import stable_seed


class EpochSampler(Sampler[int]):
    """Indices of one epoch: ``n_dagger`` from ``dagger`` and the rest from ``expert``."""

    def __init__(self, expert: np.ndarray, dagger: np.ndarray, total: int, share: float,
                 seed: int, epoch: int, rank: int = 0, world: int = 1) -> None:
        rng = np.random.default_rng([seed, epoch])
        n_dagger = round(total * share) if len(dagger) else 0
        picks = [_draw(rng, expert, total - n_dagger), _draw(rng, dagger, n_dagger)]
        order = np.concatenate(picks)
        order = order[rng.permutation(len(order))]
        self.indices = order[rank::world]
        self.dagger_fraction = n_dagger / max(total, 1)

    def __iter__(self) -> Iterator[int]:
        return iter(int(i) for i in self.indices)

    def __len__(self) -> int:
        return len(self.indices)


def _draw(rng: np.random.Generator, pool: np.ndarray, count: int) -> np.ndarray:
    """``count`` indices from ``pool``: whole permutations, then a partial one."""
    if count <= 0 or len(pool) == 0:
        return np.zeros(0, np.int64)
    reps = [pool[rng.permutation(len(pool))] for _ in range(count // len(pool))]
    reps.append(pool[rng.permutation(len(pool))[:count % len(pool)]])
    return np.concatenate(reps)


def validation_mask(dataset: ShardDataset, fraction: float, seed: int) -> np.ndarray:
    """Frames whose episode (shard file, episode id) hashes below ``fraction``."""
    import h5py

    mask = np.zeros(len(dataset), bool)
    for k, path in enumerate(dataset.files):
        with h5py.File(path, "r") as f:
            episode = f["episode"][()]
        keys = np.array([stable_seed(f"{seed}/{path.name}/{e}") % 10_000 for e in
                         range(int(episode.max(initial=-1)) + 1)])
        if len(keys):
            mask[dataset.offsets[k]:dataset.offsets[k + 1]] = keys[episode] < fraction * 10_000
    return mask


FAILED_OUTCOMES = ("stuck", "collision")


def failed_episode_frames(dataset: ShardDataset, files: Sequence[int]) -> np.ndarray:
    """(N,) bool: frames of shards ``files`` (indices into ``dataset.files``) whose episode
    ended stuck or in a collision (the shard's episode table)."""
    import h5py

    mask = np.zeros(len(dataset), bool)
    failed = [o.encode() for o in FAILED_OUTCOMES]
    for k in files:
        with h5py.File(dataset.files[k], "r") as f:
            episode = f["episode"][()]
            ids = f["episodes/id"][()][np.isin(f["episodes/outcome"][()], failed)]
        mask[dataset.offsets[k]:dataset.offsets[k + 1]] = np.isin(episode, ids)
    return mask


def weighted_pool(indices: np.ndarray, failed: np.ndarray, weight: int) -> np.ndarray:
    """``indices`` with each one where ``failed`` (per frame) is true ``weight`` times."""
    if weight <= 1:
        return indices
    repeats = np.where(failed[indices], int(weight), 1)
    return np.repeat(indices, repeats)


class Unaugmented(Dataset):
    """The frames of a :class:`ShardDataset` without augmentation (validation), sharing its
    open shards, frame offsets and small-array cache instead of reading the shards again."""

    def __init__(self, dataset: ShardDataset) -> None:
        self.dataset = dataset

    def __len__(self) -> int:
        return len(self.dataset)

    def __getitems__(self, indices: Sequence[int]) -> SampleList:
        return self.dataset.samples(indices, augment=False)

    def __getitem__(self, index: int) -> dict[str, torch.Tensor]:
        return self.__getitems__([int(index)])[0]


def validation_sample(indices: np.ndarray, frames: int | None, seed: int) -> np.ndarray:
    """``frames`` of the validation frames, drawn once with ``seed`` and kept in file order
    (all of them when None or when there are fewer): the same frames every epoch, spread over
    every shard and episode, so a smaller validation costs less without a bias."""
    if frames is None or len(indices) <= frames:
        return indices
    rng = np.random.default_rng([seed, 7919])
    return np.sort(rng.choice(indices, frames, replace=False))


class EpochPlan(Protocol):
    """What each epoch trains on beyond the expert's round 0, and what happens before it
    (DAgger: :class:`neural_rmp.training.dagger.DaggerPlan` collects a round)."""

    run: str
    failure_weight: int  # draws of a failed DAgger episode's frame per draw of another's

    def rounds(self, directory: Path, epoch: int) -> list[int]:
        """The DAgger rounds (≥ 1) of ``run`` that epoch ``epoch`` trains on."""
        ...

    def share(self, epoch: int) -> float:
        """The fraction of epoch ``epoch``'s samples drawn from those rounds."""
        ...

    def before_epoch(self, epoch: int, trainer) -> None:
        """Called before epoch ``epoch``'s data is read (on every rank)."""
        ...


class ShardDataModule(L.LightningDataModule):
    """Reads shards for training. cfg: a composed config with ``data`` (incl. ``data.loader``),
    ``vehicle``, ``expert``; ``plan``: the epochs' DAgger rounds (None: expert data only);
    ``prepare``: called once on rank 0 before the shards are read (e.g. to generate the
    missing ones)."""

    def __init__(self, cfg, plan: EpochPlan | None = None,
                 prepare: Callable[[], object] | None = None) -> None:
        super().__init__()
        self.cfg = cfg
        self.plan = plan
        self.prepare = prepare
        loader = cfg.data.loader
        self.batch_size = int(loader.batch_size)
        self.num_workers = int(loader.num_workers)
        self.val_fraction = float(loader.val_fraction)
        frames = loader.get("val_frames")
        self.val_frames = None if frames is None else int(frames)
        self.samples_per_epoch = loader.samples_per_epoch
        self.seed = int(cfg.data.seed)
        self.train_set: ShardDataset | None = None
        self.val_indices = np.zeros(0, np.int64)
        self.last_sampler: EpochSampler | None = None

    def setup(self, stage: str | None = None) -> None:
        if self.prepare is not None and (self.trainer is None or self.trainer.is_global_zero):
            with self._profiled("prepare_shards"):
                self.prepare()
        if self.trainer is not None:
            self.trainer.strategy.barrier("shards")
        self._load(0)

    def _profiled(self, action: str) -> AbstractContextManager:
        """The trainer's profiler timing ``action`` (nothing without a trainer)."""
        return nullcontext() if self.trainer is None else self.trainer.profiler.profile(action)

    def _load(self, epoch: int) -> None:
        with self._profiled("shard_index"):
            self._read_shards(epoch)

    def _read_shards(self, epoch: int) -> None:
        directory = Path(str(self.cfg.data.dir))
        rounds = [0] if self.plan is None else [0, *self.plan.rounds(directory, epoch)]
        run = None if self.plan is None else self.plan.run
        self.train_set = dataset_from_config(self.cfg, augment=True, rounds=rounds, run=run)
        self.val_set = Unaugmented(self.train_set)
        rounds = np.zeros(len(self.train_set), np.int64)  # per frame; validation: round 0 only
        manifest = read_manifest(self.train_set.directory)
        for k, path in enumerate(self.train_set.files):
            rounds[self.train_set.offsets[k]:self.train_set.offsets[k + 1]] = \
                manifest[path.name].round
        val = validation_mask(self.train_set, self.val_fraction, self.seed) & (rounds == 0)
        self.val_indices = validation_sample(np.flatnonzero(val), self.val_frames, self.seed)
        self.expert_indices = np.flatnonzero(~val & (rounds == 0))
        self.dagger_indices = np.flatnonzero(rounds > 0)
        weight = 1 if self.plan is None else int(self.plan.failure_weight)
        if weight > 1 and len(self.dagger_indices):
            dagger_files = [k for k, path in enumerate(self.train_set.files)
                            if manifest[path.name].round > 0]
            failed = failed_episode_frames(self.train_set, dagger_files)
            self.dagger_pool = weighted_pool(self.dagger_indices, failed, weight)
        else:
            self.dagger_pool = self.dagger_indices

    def _epoch(self) -> int:
        return 0 if self.trainer is None else int(self.trainer.current_epoch)

    def train_dataloader(self) -> DataLoader:
        epoch = self._epoch()
        if self.plan is not None:
            self.plan.before_epoch(epoch, self.trainer)
        if epoch > 0:
            self._load(epoch)  # DAgger may have added shards
        self.train_set.set_epoch(epoch)
        rank, world = ((self.trainer.global_rank, self.trainer.world_size) if self.trainer
                       else (0, 1))
        total = int(self.samples_per_epoch or len(self.expert_indices))
        self.last_sampler = EpochSampler(self.expert_indices, self.dagger_pool, total,
                                         self.dagger_share(epoch), self.seed, epoch, rank, world)
        self.log_info = {"epoch": epoch, "dagger_share": self.last_sampler.dagger_fraction,
                         "dagger_frames": len(self.dagger_indices)}
        return self._loader(self.train_set, self.last_sampler)

    def dagger_share(self, epoch: int) -> float:
        return 0.0 if self.plan is None else self.plan.share(epoch)

    def val_dataloader(self) -> DataLoader:
        rank, world = ((self.trainer.global_rank, self.trainer.world_size) if self.trainer
                       else (0, 1))
        return self._loader(self.val_set, self.val_indices[rank::world].tolist())

    def _loader(self, dataset, sampler) -> DataLoader:
        return DataLoader(dataset, batch_size=self.batch_size, sampler=sampler, collate_fn=collate,
                          num_workers=self.num_workers, persistent_workers=False,
                          pin_memory=torch.cuda.is_available(), drop_last=False)

    def statistics_batch(self, count: int = 4096) -> dict[str, torch.Tensor]:
        """A seeded sample of augmented training frames for the normalisation statistics."""
        rng = np.random.default_rng([self.seed, 99])
        pool = self.expert_indices
        picked = np.sort(rng.choice(pool, min(count, len(pool)), replace=False))
        return self.train_set.__getitems__(picked.tolist()).stacked
