"""The torch Dataset over expert shards: raw frames → augmentation → expert labels.

Shards are opened lazily in each process (a handle opened before a DataLoader forks its
workers would corrupt reads). A sample's augmentation is drawn from counter-based uniforms of
(seed, epoch, index), so it is the same whichever worker or batch reads it. A DataLoader with
``batch_size`` reads a whole batch through :meth:`ShardDataset.__getitems__`: one vectorised
expert call labels it. Images leave as uint8 (3, H, W); normalise them on the device.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence
from pathlib import Path

import h5py
import numpy as np
import torch
from omegaconf import OmegaConf
from torch.utils.data import Dataset, default_collate

from neural_rmp import heads
from neural_rmp.camera_views import camera_image_shape, camera_views
from neural_rmp.config import ConfigError, group_file
from neural_rmp.data.augment import (
    AugmentParams,
    augment_batch,
    hold_turn_rounds,
    sample_uniforms,
    turn_round_rule,
)
from neural_rmp.data.frames import FrameReader
from neural_rmp.data.labels import Labeller
from neural_rmp.data.shards import (
    FRAME_DATASETS,
    OPTIONAL_FRAME,
    ShardError,
    check_shard,
    read_manifest,
)
from neural_rmp.rmp.expert import Expert

INPUTS = ("waypoint", "local_velocity", "yaw_rate", "steering", "speed")
READ = (*(name for name in FRAME_DATASETS if name not in ("episode", "step", "pose")),
        *OPTIONAL_FRAME)
EXTRA = ("extra_obstacles", "extra_valid")  # the recording expert's points beyond the scan
CHUNK_CACHE = 8 << 20  # bytes of HDF5 chunk cache per dataset


def check_rear_beams(path: Path, f: h5py.File, rear_beams: int) -> None:
    """ShardError unless shard ``f`` was recorded by an expert casting ``rear_beams`` beams into
    the laser's blind sector (``rear_sensing=map``), stored as its first extra obstacle points."""
    try:
        recorded = OmegaConf.create(str(f.attrs["config"])).expert
        sensing, beams = str(recorded.rear_sensing), int(recorded.rear_beams)
    except Exception as exc:
        raise ShardError(f"{path}: no recording expert config to check its rear beams "
                         f"({type(exc).__name__}: {exc})") from None
    if sensing != "map" or beams != rear_beams or f["extra_obstacles"].shape[1] < rear_beams:
        raise ShardError(f"{path}: recorded with expert.rear_sensing={sensing}, rear_beams="
                         f"{beams}; a label with the rear beams needs rear_sensing=map "
                         f"with rear_beams={rear_beams}")


class SampleList(Sequence):
    """Per-sample dicts of one batch, made on demand, plus the batch already stacked
    (``stacked``, which :func:`collate` hands on as it is)."""

    def __init__(self, stacked: dict[str, torch.Tensor], count: int) -> None:
        self.stacked = stacked
        self.count = count

    def __len__(self) -> int:
        return self.count

    def __getitem__(self, k):
        if isinstance(k, slice):
            return [self[i] for i in range(*k.indices(self.count))]
        if not -self.count <= k < self.count:
            raise IndexError(k)
        return {name: t[k] for name, t in self.stacked.items()}


def collate(samples):
    """DataLoader collate_fn: the stacked batch of a SampleList, else torch's default."""
    if isinstance(samples, SampleList):
        return samples.stacked
    return default_collate(samples)


class ShardDataset(Dataset):
    """All complete shards of a data directory (optionally only some DAgger ``rounds`` or
    ``files``). ``verify``: ``size`` or ``checksum`` against the manifest; ``on_corrupt``:
    ``fail`` raises ShardError naming the file, ``skip`` warns and leaves the shard out.
    When the small per-frame arrays (all but the images) of the selected shards fit in
    ``cache_mb`` MB, each process keeps them in memory after first reading a shard (about
    1 kB per frame); images are always read frame by frame."""

    def __init__(self, directory: str | Path, expert: Expert, augment: AugmentParams | None = None,
                 seed: int = 0, rounds: Sequence[int] | None = None,
                 files: Sequence[str] | None = None, verify: str = "size",
                 on_corrupt: str = "fail", cache_mb: float = 1024.0,
                 run: str | None = None, labels: Sequence[str] = (),
                 rear_beams: int = 0, turn_round: tuple[float, float] | None = None) -> None:
        self.turn_round = turn_round  # (angle rad, speed m/s): data.turn_round's state rule
        self.directory = Path(directory)
        self.extra_labels = tuple(labels)  # heads labelled beyond heads.ALWAYS_LABELLED
        self.rear_beams = int(rear_beams)  # the rear beams a head with them is labelled with
        if self.rear_beams and expert.params.rear_sensing != "map":
            raise ConfigError(f"config key model.net.head: the {', '.join(self.extra_labels)} "
                              "label needs expert.rear_sensing=map; got rear_sensing="
                              f"{expert.params.rear_sensing}")
        if on_corrupt not in ("fail", "skip") or verify not in ("size", "checksum"):
            raise ValueError(f"on_corrupt must be fail|skip and verify size|checksum, got "
                             f"{on_corrupt!r}, {verify!r}")
        manifest = read_manifest(self.directory)
        if not manifest:
            raise ShardError(f"{self.directory / 'manifest.json'}: no complete shards (generate "
                             "them with python -m neural_rmp.data.generate)")
        records = [r for name, r in manifest.items()
                   if (rounds is None or r.round in rounds) and (files is None or name in files)
                   and (run is None or r.round == 0 or r.run == run)]
        self.files: list[Path] = []
        counts = []
        self.skipped: list[tuple[Path, str]] = []
        for record in records:
            path = self.directory / record.file
            try:
                frames = check_shard(path, record, verify)
            except ShardError as exc:
                if on_corrupt == "fail":
                    raise
                warnings.warn(f"skipping shard: {exc}", stacklevel=2)
                self.skipped.append((path, str(exc)))
                continue
            if frames:
                self.files.append(path)
                counts.append(frames)
        if not self.files:
            raise ShardError(f"{self.directory}: no readable frames in the selected shards")
        self.offsets = np.concatenate(([0], np.cumsum(counts))).astype(np.int64)
        self.augment = augment or AugmentParams(enabled=False)
        self.seed = seed
        self.epoch = 0
        self.expert = expert
        # an expert with rear_sensing=none labels from the scan alone: the recording expert's
        # rear points (map or memory) are not read, and shards may differ in their number
        self.use_extra = expert.params.rear_sensing != "none"
        self.names = READ if self.use_extra else tuple(n for n in READ if n not in EXTRA)
        self._geometry()
        self._handles: list[dict] | None = None
        self._pid = -1
        self._small: dict[str, np.ndarray] | None = None
        self._small_pid = -1
        self.cache_small = self._small_bytes() <= cache_mb * 1e6

    def _small_bytes(self) -> int:
        """Bytes of all frames' small arrays (everything but the images)."""
        with h5py.File(self.files[0], "r") as f:
            per_frame = sum(f[name].dtype.itemsize * int(np.prod(f[name].shape[1:]))
                            for name in self.names if name != "images" and name in f)
        return per_frame * len(self)

    def _geometry(self) -> None:
        """Laser geometry and frame shapes, which every shard must share (and the number of
        extra obstacle points, unless the labelling expert ignores them)."""
        reference = None
        extra = 0
        for path in self.files:
            with h5py.File(path, "r") as f:
                geometry = (f["laser/angles"][()], f["laser"].attrs["mount"],
                            f["images"].shape[1:])
                extra = max(extra, f["extra_obstacles"].shape[1]) if self.use_extra else 0
                if self.rear_beams:
                    check_rear_beams(path, f, self.rear_beams)
            if reference is None:
                reference = geometry
            elif not (np.array_equal(geometry[0], reference[0])
                      and np.array_equal(geometry[1], reference[1])
                      and geometry[2:] == reference[2:]):
                raise ShardError(f"{path}: laser geometry or image size differ "
                                 f"from {self.files[0]}")
        angles, mount, self.image_shape = reference
        self.extra_points = extra  # shards with fewer rear points are padded, marked invalid
        self.labeller = Labeller(self.expert, angles, mount, self.extra_labels,
                                 self.rear_beams)

    def _pad_extra(self, name: str, values: np.ndarray) -> np.ndarray:
        """A shard's extra obstacle points padded to ``extra_points`` (zeros, not valid), so
        that shards recorded by experts with and without rear points read together."""
        missing = self.extra_points - values.shape[1] if name in EXTRA else 0
        if missing <= 0:
            return values
        return np.pad(values, [(0, 0), (0, missing)] + [(0, 0)] * (values.ndim - 2))

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_handles"], state["_pid"] = None, -1
        state["_small"], state["_small_pid"] = None, -1
        return state

    def __len__(self) -> int:
        return int(self.offsets[-1])

    def set_epoch(self, epoch: int) -> None:
        """Draw new augmentations (the Lightning DataModule calls this each epoch)."""
        self.epoch = int(epoch)

    def _open(self) -> list[dict[str, h5py.Dataset]]:
        """This process's open shards, as their per-frame datasets."""
        if self._handles is None or self._pid != os.getpid():
            self._handles = []
            for path in self.files:
                try:
                    f = h5py.File(path, "r", rdcc_nbytes=CHUNK_CACHE, rdcc_nslots=10007)
                except OSError as exc:
                    raise ShardError(f"{path}: cannot be opened ({exc})") from None
                self._handles.append({"file": f, "frames": None,
                                      **{name: f[name] if name in f else None
                                         for name in self.names}})
            self._pid = os.getpid()
        return self._handles

    def close(self) -> None:
        if self._handles is not None and self._pid == os.getpid():
            for handle in self._handles:
                if handle["frames"] is not None:
                    handle["frames"].close()
                handle["file"].close()
        self._handles = None

    def read(self, indices: Sequence[int]) -> dict[str, np.ndarray]:
        """Stored frames (float64, uint8 images) at global ``indices``, in their order."""
        indices = np.asarray(indices, dtype=np.int64)
        if indices.size and (indices.min() < 0 or indices.max() >= len(self)):
            raise IndexError(f"index out of range [0, {len(self)})")
        handles = self._open()
        shard = np.searchsorted(self.offsets, indices, side="right") - 1
        local = indices - self.offsets[shard]
        if self.cache_small:  # one gather per array over all shards
            out = {name: values[indices] for name, values in self._small_arrays(handles).items()}
            out["images"] = self._read_images(handles, shard, local)
            return out
        out: dict[str, np.ndarray] = {}
        for s in np.unique(shard):
            rows = np.flatnonzero(shard == s)
            unique, inverse = np.unique(local[rows], return_inverse=True)
            for name in self.names:
                if name == "images":
                    continue
                try:
                    values = self._pad_extra(name, self._values(handles[s], name, unique))
                except Exception as exc:
                    raise ShardError(f"{self.files[s]}: cannot read {name!r} ({exc})") from None
                if name not in out:
                    out[name] = np.empty((len(indices), *values.shape[1:]), values.dtype)
                out[name][rows] = values[inverse]
        out["images"] = self._read_images(handles, shard, local)
        return out

    def _small_arrays(self, handles: list[dict]) -> dict[str, np.ndarray]:
        """Every shard's small per-frame arrays, concatenated in global frame order (read once
        per process when they fit in ``cache_mb``)."""
        if self._small is None or self._small_pid != os.getpid():
            parts: dict[str, list[np.ndarray]] = {n: [] for n in self.names if n != "images"}
            for s, handle in enumerate(handles):
                for name, part in parts.items():
                    try:
                        part.append(self._pad_extra(name, self._values(handle, name)))
                    except Exception as exc:
                        raise ShardError(f"{self.files[s]}: cannot read {name!r} ({exc})") \
                            from None
            self._small = {name: np.concatenate(part) for name, part in parts.items()}
            self._small_pid = os.getpid()
        return self._small

    @staticmethod
    def _values(handle: dict, name: str, rows: np.ndarray | None = None) -> np.ndarray:
        """A per-frame dataset of one open shard at increasing ``rows`` (None: every frame);
        an optional dataset the shard lacks (``OPTIONAL_FRAME``) reads as False."""
        ds = handle[name]
        if ds is None:
            count = handle["images"].shape[0] if rows is None else len(rows)
            return np.zeros(count, dtype=bool)
        return ds[()] if rows is None else ds[rows]

    def _read_images(self, handles: list[dict], shard: np.ndarray,
                     local: np.ndarray) -> np.ndarray:
        """uint8 images (N, H, W, 3) of frames ``local`` of shards ``shard``: frames of shards
        stored as unfiltered one-frame chunks are read straight into the batch, one ``preadv``
        each, in the batch's order; other shards through h5py."""
        images = np.empty((len(local), *self.image_shape), np.uint8)
        flat = images.reshape(len(local), -1)
        readers: dict[int, FrameReader] = {}
        for s in np.unique(shard).tolist():
            handle = handles[s]
            try:  # one frame per chunk: frame reads beat an HDF5 selection
                if handle["frames"] is None:
                    handle["frames"] = FrameReader(self.files[s], handle["images"])
            except Exception as exc:
                raise ShardError(f"{self.files[s]}: cannot read 'images' ({exc})") from None
            readers[s] = handle["frames"]
        if all(r.fd is not None for r in readers.values()):
            for k, (s, i) in enumerate(zip(shard.tolist(), local.tolist(), strict=True)):
                try:
                    readers[s].read_into(i, flat[k])
                except OSError as exc:
                    raise ShardError(f"{self.files[s]}: cannot read 'images' ({exc})") from None
            return images
        for s in np.unique(shard):
            rows = np.flatnonzero(shard == s)
            try:
                images[rows] = handles[s]["frames"].read(local[rows])
            except Exception as exc:
                raise ShardError(f"{self.files[s]}: cannot read 'images' ({exc})") from None
        return images

    def batch(self, indices: Sequence[int], augment: bool = True) -> dict[str, np.ndarray]:
        """Frames at ``indices``, augmented (when enabled) and labelled, as numpy arrays."""
        raw = self.read(indices)
        if augment and self.augment.enabled:
            draws = sample_uniforms(self.seed, self.epoch, np.asarray(indices), 8)
            augmented = augment_batch(raw, self.augment, draws)
            raw = augmented if self.turn_round is None else \
                hold_turn_rounds(raw, augmented, *self.turn_round)
        raw.update(self.labeller(raw))
        raw["index"] = np.asarray(indices, dtype=np.int64)
        return raw

    def __getitems__(self, indices: Sequence[int]) -> SampleList:
        """The samples at ``indices`` (a list of per-sample dicts that also carries the stacked
        batch, which :func:`collate` hands on without restacking)."""
        return self.samples(indices)

    def samples(self, indices: Sequence[int], augment: bool = True) -> SampleList:
        """:meth:`__getitems__`, augmented or not."""
        b = self.batch(indices, augment)
        stacked = {"image": torch.from_numpy(np.ascontiguousarray(
            b["images"].transpose(0, 3, 1, 2))), "index": torch.from_numpy(b["index"])}
        stacked.update({name: torch.from_numpy(b[name].astype(np.float32)) for name in
                        (*INPUTS, *self.labeller.heads)})
        return SampleList(stacked, len(indices))

    def __getitem__(self, index: int) -> dict[str, torch.Tensor]:
        return self.__getitems__([int(index)])[0]


def dataset_from_config(cfg, augment: bool = True, rounds: Sequence[int] | None = None,
                        run: str | None = None) -> ShardDataset:
    """The ShardDataset of a composed config (``data``, ``vehicle``, ``expert`` nodes);
    ``rounds`` overrides ``data.rounds``; ``run``: only that DAgger run's rounds ≥ 1."""
    data = cfg.data
    params = (AugmentParams.from_config(data.augment, group_file("data", str(data.name)))
              if augment else AugmentParams(enabled=False))
    if rounds is None and data.rounds is not None:
        rounds = [int(r) for r in data.rounds]
    trained = (cfg.get("model") or {}).get("net") is not None  # a training config: its head too
    spec = heads.from_config(cfg) if trained else None
    dataset = ShardDataset(str(data.dir), Expert.from_config(cfg), params, int(data.seed),
                           rounds, verify=str(data.verify), on_corrupt=str(data.on_corrupt),
                           run=run, labels=(spec.name,) if spec else (),
                           rear_beams=int(cfg.expert.rear_beams) if spec and spec.rear_beams
                           else 0, turn_round=turn_round_rule(cfg))
    expected = camera_image_shape(data.camera)
    if tuple(dataset.image_shape) != expected:
        raise ShardError(f"{data.dir}: images are {list(dataset.image_shape)} but data.camera "
                         f"(views {list(camera_views(data.camera))}) makes "
                         f"{list(expected)}; set data.camera to the camera the shards were "
                         "made with")
    return dataset
