"""Loss curves from TensorBoard logs: the values written are the values read, per epoch; a run
without logs or without a curve is one clear error; the picture is written."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from torch.utils.tensorboard import SummaryWriter

from neural_rmp.viz.curves import CurveError, epoch_curves, main

ROOT = Path(__file__).resolve().parents[1]


def fake_run(path: Path, epochs: int, with_driving: bool = True) -> dict[str, list[float]]:
    """A run directory whose logs hold per-epoch curves (written out of step order)."""
    rng = np.random.default_rng(epochs)
    curves = {"val/loss": list(20.0 / np.arange(1, epochs + 1)),
              "train/loss_epoch": list(rng.uniform(5, 10, epochs))}
    if with_driving:
        curves["closed_loop/reached_pct"] = list(rng.uniform(50, 100, epochs))
    writer = SummaryWriter(str(path / "tensorboard"))
    for epoch in reversed(range(epochs)):
        for tag, values in curves.items():
            writer.add_scalar(tag, values[epoch], global_step=100 * (epoch + 1) - 1)
    writer.close()
    return curves


def test_the_curves_read_are_the_curves_written_in_epoch_order(tmp_path):
    written = fake_run(tmp_path / "a", epochs=5)
    read = epoch_curves(tmp_path / "a")
    for tag, values in written.items():
        assert read[tag] == pytest.approx(values, rel=1e-6)


def test_missing_logs_or_curves_are_one_clear_error(tmp_path):
    with pytest.raises(CurveError, match="no TensorBoard logs"):
        epoch_curves(tmp_path / "nothing")
    fake_run(tmp_path / "b", epochs=3, with_driving=False)
    with pytest.raises(CurveError, match="closed_loop/reached_pct"):
        epoch_curves(tmp_path / "b")


def test_the_cli_writes_the_picture_and_refuses_a_bad_run(tmp_path):
    fake_run(tmp_path / "a", epochs=4)
    fake_run(tmp_path / "c", epochs=6)
    out = tmp_path / "loss.png"
    main(["--out", str(out), f"a={tmp_path / 'a'}", f"c={tmp_path / 'c'}"])
    assert out.stat().st_size > 10_000
    bad = subprocess.run([sys.executable, "-m", "neural_rmp.viz.curves", "--out",
                          str(tmp_path / "x.png"), f"x={tmp_path / 'nothing'}"],
                         capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode == 2 and "no TensorBoard logs" in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1
