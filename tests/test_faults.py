"""Faults injected into real runs: SIGKILL during training and evaluation, and two writers of
one shard at once (SIGKILL during generation: tests/test_data.py). Nothing may be left that
reads as complete, a re-run finishes the work, and a resumed training ends bit for bit where an
uninterrupted one does."""

from __future__ import annotations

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

from neural_rmp.data.shards import check_shard, read_manifest

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONHASHSEED": "0"}


def start(*args: str, cwd: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, *args], cwd=cwd, env=ENV, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def kill_when(proc: subprocess.Popen, ready, timeout: float = 240.0) -> None:
    """SIGKILL ``proc`` as soon as ``ready()`` holds (fails if it ends first)."""
    deadline = time.monotonic() + timeout
    while not ready():
        assert proc.poll() is None, f"ended before the fault: {proc.communicate()[1][-2000:]}"
        assert time.monotonic() < deadline, "the fault point never came"
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL


def assert_manifest_complete(directory: Path) -> dict:
    """Every shard the manifest lists is complete and valid; no listed file is missing."""
    manifest = read_manifest(directory)
    for name, record in manifest.items():
        assert check_shard(directory / name, record, verify="checksum") == record.frames
    return manifest


def generate_args(directory: Path, run_dir: Path) -> list[str]:
    return ["-m", "neural_rmp.data.generate", "data=tiny", f"data.dir={directory}",
            f"hydra.run.dir={run_dir}"]


def test_two_writers_of_one_shard_both_finish_and_write_each_shard_once(tmp_path):
    data = tmp_path / "data"
    procs = [start(*generate_args(data, tmp_path / f"run{k}"), cwd=tmp_path) for k in (0, 1)]
    outputs = [p.communicate(timeout=300) for p in procs]
    for p, (_, err) in zip(procs, outputs, strict=True):
        assert p.returncode == 0, err[-3000:]
    manifest = assert_manifest_complete(data)
    assert len(manifest) == 2 and not list(data.glob(".*.tmp"))
    skipped = sum(out.count("complete already (skipped)") for out, _ in outputs)
    assert skipped == 2  # each shard written by one process, found complete by the other


def train_args(data: Path, runs: Path, run_dir: Path, *overrides: str) -> list[str]:
    return [str(ROOT / "train.py"), "experiment=smoke", f"data.dir={data}",
            f"paths.runs_dir={runs}", f"hydra.run.dir={run_dir}", "trainer.max_epochs=2",
            "data.loader.num_workers=0", *overrides]


@pytest.fixture(scope="module")
def smoke_data(tmp_path_factory) -> Path:
    directory = tmp_path_factory.mktemp("fault_data") / "data"
    done = subprocess.run([sys.executable, *generate_args(directory, directory.parent / "gen")],
                          cwd=directory.parent, env=ENV, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    return directory


def test_sigkill_during_training_then_resume_equals_an_uninterrupted_run(tmp_path, smoke_data):
    for name in ("whole", "cut"):
        shutil.copytree(smoke_data, tmp_path / f"data_{name}")
    whole = subprocess.run([sys.executable, *train_args(
        tmp_path / "data_whole", tmp_path / "runs_whole", tmp_path / "runs_whole/smoke_rmp/whole")],
                           cwd=ROOT, env=ENV,
                           capture_output=True, text=True, timeout=600)
    assert whole.returncode == 0, whole.stderr[-3000:]
    cut_dir = tmp_path / "runs/smoke_rmp/cut"  # where ckpt_path=last looks
    proc = start(*train_args(tmp_path / "data_cut", tmp_path / "runs", cut_dir), cwd=ROOT)
    # killed in epoch 1, after epoch 0's checkpoint (during DAgger collection or training)
    kill_when(proc, lambda: (cut_dir / "checkpoints" / "last.ckpt").is_file())
    assert not (cut_dir / "metrics.json").exists()
    assert_manifest_complete(tmp_path / "data_cut")
    resumed = subprocess.run([sys.executable, *train_args(
        tmp_path / "data_cut", tmp_path / "runs", tmp_path / "runs/smoke_rmp/resumed",
        "ckpt_path=last")],
                             cwd=ROOT,
                             env=ENV, capture_output=True, text=True, timeout=600)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    a, b = (torch.load(tmp_path / run / "checkpoints/last.ckpt", map_location="cpu",
                       weights_only=False)
            for run in ("runs_whole/smoke_rmp/whole", "runs/smoke_rmp/resumed"))
    assert a["epoch"] == b["epoch"] == 1
    for key, value in a["state_dict"].items():
        assert torch.equal(value, b["state_dict"][key]), key
    left = assert_manifest_complete(tmp_path / "data_whole")
    right = assert_manifest_complete(tmp_path / "data_cut")
    assert sorted(left) == sorted(right) and any(r.round >= 1 for r in left.values())
    for name in left:  # the same DAgger rounds were collected
        with h5py.File(tmp_path / "data_whole" / name) as f, \
                h5py.File(tmp_path / "data_cut" / name) as g:
            for key in ("images", "pose", "controls"):
                np.testing.assert_array_equal(f[key][()], g[key][()])


def test_sigkill_during_evaluation_leaves_no_results(tmp_path):
    run = tmp_path / "eval"
    proc = start(str(ROOT / "evaluate.py"), "spaces=[home_h1,office_h1]", "episodes=40",
                 "plot_episodes=2", f"hydra.run.dir={run}", cwd=tmp_path)
    # killed once the first space's figure is written, while the second space runs
    kill_when(proc, lambda: bool(list(run.glob("trajectories_*.png"))))
    assert not (run / "metrics.json").exists() and not (run / "table.md").exists()
    import matplotlib.image

    for path in run.iterdir():  # what is there under its own name is whole
        if path.suffix == ".png" and not path.name.startswith("."):
            assert matplotlib.image.imread(path).shape[0] > 100
        elif path.suffix == ".npz" and not path.name.startswith("."):
            assert len(np.load(path, allow_pickle=True).files) > 0
