"""Look randomisation in generation (data.looks): the same episodes, driven in other looks."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest

from neural_rmp.config import compose
from neural_rmp.data.generate import generate
from neural_rmp.data.shards import ShardError, read_manifest


def episodes_by_start(directory: Path) -> dict[tuple, dict[str, np.ndarray]]:
    """Each stored episode's frames (images, scan, pose), keyed by its rounded start pose."""
    (name,) = read_manifest(directory)
    out = {}
    with h5py.File(directory / name, "r") as f:
        assert "looks" in f.attrs
        first, count = f["episodes/first"][()], f["episodes/frames"][()]
        for k, start in enumerate(f["episodes/start"][()]):
            rows = slice(int(first[k]), int(first[k] + count[k]))
            out[tuple(np.round(start, 4))] = {n: f[n][rows] for n in ("images", "scan", "pose")}
    return out


def test_looks_spread_episodes_over_styles_with_the_same_driving(tmp_path):
    common = ["data=tiny", "data.spaces=[home_01]", "data.episodes_per_space=3", "data.cars=3"]
    one, three = tmp_path / "one", tmp_path / "three"
    generate(compose("generate", [*common, f"data.dir={one}"]))
    generate(compose("generate", [*common, f"data.dir={three}", "data.looks=3"]))
    own, spread = episodes_by_start(one), episodes_by_start(three)
    assert own.keys() == spread.keys() and len(own) >= 2
    same_look = 0
    for start, frames in own.items():
        other = spread[start]
        # the driving does not depend on the look: same poses and scans
        np.testing.assert_array_equal(frames["pose"], other["pose"])
        np.testing.assert_array_equal(frames["scan"], other["scan"])
        same_look += int(np.array_equal(frames["images"], other["images"]))
    assert same_look == 1  # only the first episode keeps the space's own look
    with pytest.raises(ShardError, match=r"data\.looks=1, but the config asks for data\.looks=3"):
        generate(compose("generate", [*common, f"data.dir={one}", "data.looks=3"]))
