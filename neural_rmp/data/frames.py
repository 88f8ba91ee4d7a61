"""Frames of a one-frame-per-chunk HDF5 image dataset (a shard's ``images``), read straight
into a buffer where the chunks are unfiltered."""

from __future__ import annotations

import os
from pathlib import Path

import h5py
import numpy as np


class FrameReader:
    """Frames of a one-frame-per-chunk image dataset. When the chunks are stored unfiltered
    (the default), their byte offsets are listed once and frames are read with ``os.preadv``,
    bypassing HDF5's chunk lookup (several times faster); otherwise through h5py."""

    def __init__(self, path: str | Path, ds: h5py.Dataset) -> None:
        self.ds = ds
        self.shape = ds.shape[1:]
        self.nbytes = int(np.prod(self.shape)) * ds.dtype.itemsize
        self.offsets: np.ndarray | None = None
        self.fd: int | None = None
        if (hasattr(os, "preadv") and ds.compression is None and not ds.shuffle
                and ds.chunks == (1, *self.shape)):
            offsets = np.full(ds.shape[0], -1, dtype=np.int64)

            def note(info) -> None:
                if info.size == self.nbytes:
                    offsets[info.chunk_offset[0]] = info.byte_offset

            ds.id.chunk_iter(note)
            if (offsets >= 0).all():  # every frame is one whole unfiltered chunk
                self.offsets = offsets
                self.fd = os.open(path, os.O_RDONLY)

    def read(self, frames: np.ndarray) -> np.ndarray:
        """uint8 frames at shard-local indices ``frames`` (N, H, W, 3)."""
        if self.fd is None:
            return np.stack([self.ds[int(i)] for i in frames])
        out = np.empty((len(frames), *self.shape), self.ds.dtype)
        flat = out.reshape(len(frames), -1).view(np.uint8)
        for k, i in enumerate(frames):
            self.read_into(int(i), flat[k])
        return out

    def read_into(self, frame: int, out: np.ndarray) -> None:
        """Frame ``frame`` into the contiguous uint8 buffer ``out`` (nbytes), one ``preadv``
        (only when ``fd`` is set: unfiltered one-frame chunks)."""
        got = os.preadv(self.fd, [out], int(self.offsets[frame]))
        if got != self.nbytes:
            raise OSError(f"frame {frame}: short read ({got} of {self.nbytes} bytes)")

    def close(self) -> None:
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None
