"""Atomic writes: an interrupted write leaves neither a half file nor a temporary one."""

from __future__ import annotations

import json

import pytest

from neural_rmp.io import atomic_path, write_json


def test_write_json_round_trip(tmp_path):
    path = write_json(tmp_path / "sub" / "a.json", {"x": [1, 2]})
    assert json.loads(path.read_text()) == {"x": [1, 2]}
    assert [p.name for p in path.parent.iterdir()] == ["a.json"]


def test_interrupted_write_keeps_the_old_file(tmp_path):
    target = tmp_path / "a.json"
    write_json(target, {"old": True})
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text('{"half": ')
        raise RuntimeError("killed mid-write")
    assert json.loads(target.read_text()) == {"old": True}
    assert [p.name for p in tmp_path.iterdir()] == ["a.json"]


def test_saved_figures_are_palette_pngs_that_look_the_same(tmp_path):
    """save_figure stores a PNG with a 256-colour palette: the same picture as full colour to a
    few grey levels, in fewer bytes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from PIL import Image

    from neural_rmp.io import save_figure

    def figure():
        fig, ax = plt.subplots(figsize=(4, 3))
        x = np.linspace(0, 6, 200)
        for k in range(6):
            ax.plot(x, np.sin(x + k), label=f"curve {k}")
        ax.imshow(np.outer(np.arange(50), np.ones(50)), extent=(0, 2, -1, 0), cmap="viridis")
        ax.legend()
        return fig

    small = save_figure(figure(), tmp_path / "palette.png")
    full = save_figure(figure(), tmp_path / "full.png", palette=False)
    with Image.open(small) as a, Image.open(full) as b:
        assert a.mode == "P" and b.mode in ("RGB", "RGBA")
        pa = np.asarray(a.convert("RGB"), float)
        pb = np.asarray(b.convert("RGB"), float)
    assert pa.shape == pb.shape
    assert np.abs(pa - pb).mean() < 2.0 and np.percentile(np.abs(pa - pb), 99) < 16
    assert small.stat().st_size < full.stat().st_size
    assert not list(tmp_path.glob(".*tmp"))  # no temporary file left
