"""Recorded logs: format checks, import with expert labels, fine-tuning on a new visual style."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
import torch
from omegaconf import open_dict

from neural_rmp.config import ConfigError, compose
from neural_rmp.data.dataset import ShardDataset
from neural_rmp.data.logs import LogError, import_log, read_log, record_log
from neural_rmp.data.shards import check_shard, read_manifest
from neural_rmp.models.checkpoint import load_network
from neural_rmp.rmp import Expert
from neural_rmp.training.run import train

MEMORY = "expert.rear_sensing=memory"  # what labels a log (it has no map of the space)


def smoke_cfg(*overrides: str):
    return compose("train", ["experiment=smoke", MEMORY, *overrides])


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    """A smoke rmp checkpoint trained on expert data labelled like logs (obstacle memory)."""
    from neural_rmp.data.generate import generate

    root = tmp_path_factory.mktemp("base")
    generate(smoke_cfg(f"data.dir={root / 'data'}"))
    cfg = smoke_cfg(f"data.dir={root / 'data'}", f"paths.runs_dir={root}", "dagger=off")
    with open_dict(cfg):
        cfg.output_dir = str(root / "run")
    _, objects = train(cfg)
    return objects["checkpoints"] / "last.ckpt"


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    """Two logs of the expert in home_01 rendered in another visual style (train, validation),
    imported into two shard directories."""
    root = tmp_path_factory.mktemp("logs")
    cfg = smoke_cfg()
    out = {}
    for part, seed, episodes in (("train", 1, 8), ("val", 2, 3)):
        log = record_log("home_01", cfg, root / f"{part}.h5", episodes=episodes, seed=seed,
                         style="night", max_steps=120)
        import_log(log, cfg, root / part)
        out[part] = root / part
        out[f"{part}_log"] = log
    return out


def test_imported_log_is_a_shard_with_the_experts_labels(logs):
    manifest = read_manifest(logs["train"])
    (record,) = manifest.values()
    assert record.file.startswith("log-train_r00") and record.episodes == 8
    assert check_shard(logs["train"] / record.file) == record.frames
    data = read_log(logs["train_log"])
    with h5py.File(logs["train"] / record.file, "r") as f:
        np.testing.assert_array_equal(f["images"][()], data["images"])
        np.testing.assert_allclose(f["scan"][()], data["scan"], rtol=1e-6)
        stored_controls = f["controls"][()]
    expert = Expert.from_config(smoke_cfg())
    dataset = ShardDataset(logs["train"], expert)
    labels = dataset.batch(np.arange(len(dataset)), augment=False)
    # labels at load time are the expert's decisions while importing (memory included)
    np.testing.assert_allclose(labels["controls"], stored_controls, rtol=0, atol=1e-9)


def test_bad_logs_are_one_clear_error(logs, tmp_path):
    with pytest.raises(LogError, match="does not exist"):
        read_log(tmp_path / "none.h5")
    broken = tmp_path / "broken.h5"
    with h5py.File(logs["train_log"], "r") as src, h5py.File(broken, "w") as dst:
        for name in ("images", "scan", "speed", "steering", "waypoint"):
            dst.create_dataset(name, data=src[name][()])
        dst.create_dataset("laser/angles", data=src["laser/angles"][()])
    with pytest.raises(LogError, match=r"broken\.h5: missing dataset\(s\) yaw_rate"):
        read_log(broken)
    with h5py.File(broken, "a") as f:
        f.create_dataset("yaw_rate", data=np.full(len(f["speed"]), np.nan))
        f.attrs["dt"] = 0.1
    with pytest.raises(LogError, match="yaw_rate holds NaN"):
        read_log(broken)


def validation_loss(net, directory) -> float:
    dataset = ShardDataset(directory, Expert.from_config(smoke_cfg()))
    batch = dataset.batch(np.arange(len(dataset)), augment=False)
    inputs = {"image": torch.from_numpy(batch["images"].transpose(0, 3, 1, 2).copy()),
              **{k: torch.from_numpy(batch[k]).float() for k in
                 ("waypoint", "local_velocity", "yaw_rate", "steering")}}
    with torch.no_grad():
        error = net.eval()(inputs) - net.normalise(torch.from_numpy(batch[net.head]).float())
    return float(error.square().reshape(len(error), -1).sum(1).mean())


def test_finetuning_fits_the_new_style_logs_without_losing_held_out_ones(base, logs, tmp_path):
    """The claim this smoke-sized run supports: fine-tuning lowers the loss on the logs it is
    tuned on (by more than 3 %), and on held-out logs of the same style it does not get worse
    by more than 10 % (it moves within noise there: measured 40.1 -> 39.0 and 40.0 -> 40.9
    with two expert versions). A held-out gain needs a larger network and more data than a
    test can train."""
    before = validation_loss(load_network(base).net, logs["train"])
    held_before = validation_loss(load_network(base).net, logs["val"])
    cfg = compose("train", ["experiment=finetune", MEMORY, f"init_from={base}",
                            f"data.dir={logs['train']}", f"paths.runs_dir={tmp_path}",
                            "trainer.max_epochs=5", "data.loader.num_workers=0",
                            "data.loader.val_fraction=0.0", "model.module.lr=3e-4"])
    with open_dict(cfg):
        cfg.output_dir = str(tmp_path / "finetune")
    _, objects = train(cfg)
    tuned = objects["module"].net
    assert cfg.model.name == "rmp" and tuned.stats_ready  # the checkpoint's normalisation
    after = validation_loss(tuned, logs["train"])
    assert after < 0.97 * before, (before, after)  # measured: 62.5 -> 56.6
    held_after = validation_loss(tuned, logs["val"])
    assert held_after < 1.10 * held_before, (held_before, held_after)


def test_finetune_needs_imported_logs_and_a_checkpoint(tmp_path, checkpoints):
    from neural_rmp.data.shards import ShardError

    cfg = compose("train", ["experiment=finetune", f"init_from={checkpoints['rmp']}",
                            f"data.dir={tmp_path / 'empty'}", f"paths.runs_dir={tmp_path}"])
    with open_dict(cfg):
        cfg.output_dir = str(tmp_path / "x")
    with pytest.raises(ShardError, match="no imported logs"):
        train(cfg)
    cfg.init_from = str(tmp_path / "none.ckpt")
    with pytest.raises(ConfigError, match="init_from"):
        train(cfg)
