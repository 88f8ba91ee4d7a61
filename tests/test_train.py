"""Training: config composition, smoke runs per head, exact resume, DAgger, DDP, NaN guard."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import lightning as L
import numpy as np
import pytest
import torch
from omegaconf import open_dict

from neural_rmp.camera_views import camera_image_shape
from neural_rmp.config import ConfigError, compose
from neural_rmp.data.dataset import ShardDataset
from neural_rmp.data.shards import ShardError, read_manifest
from neural_rmp.models.build import build_net
from neural_rmp.models.module import NonFiniteLossError
from neural_rmp.rmp import Expert
from neural_rmp.training.dagger import Schedule, check_dagger, rounds_within_cap
from neural_rmp.training.run import train

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENTS = ("smoke", "demo", "cpu", "cpu_e6", "cpu_onecycle", "cpu_fast", "cpu_wide90",
               "cpu_faithful", "paper")
HEADS = ("rmp", "depth", "controls")


def smoke_cfg(tmp_path: Path, base: Path, *overrides: str, name: str = "run"):
    data = tmp_path / f"data_{name}"
    if not data.exists():
        shutil.copytree(base, data)
    cfg = compose("train", ["experiment=smoke", f"data.dir={data}",
                            f"paths.runs_dir={tmp_path / 'runs'}", *overrides])
    with open_dict(cfg):
        cfg.output_dir = str(tmp_path / "runs" / cfg.name / name)
    return cfg


@pytest.mark.parametrize("experiment", EXPERIMENTS)
@pytest.mark.parametrize("head", HEADS)
def test_every_experiment_composes_and_builds(experiment, head):
    cfg = compose("train", [f"experiment={experiment}", f"model={head}"])
    assert cfg.model.net.head == head and cfg.name == f"{experiment}_{head}"
    net = build_net(cfg)
    rear = experiment in ("cpu", "cpu_e6", "cpu_onecycle", "cpu_fast", "cpu_wide90")
    full_circle = head == "depth" and rear  # depth_sector: all
    assert net.head == ("depth_all" if full_circle else head)
    height, width, _ = camera_image_shape(cfg.data.camera)
    batch = {"image": torch.zeros(2, 3, height, width, dtype=torch.uint8),
             "waypoint": torch.ones(2, 2), "local_velocity": torch.zeros(2, 2),
             "yaw_rate": torch.zeros(2)}
    with torch.no_grad():
        assert net.eval()(batch).shape == (2, *net.label_shape)
    assert net.views == (2 if rear else 1)  # the rear view: cpu; faithful: front
    if head == "depth":  # cpu: the full circle, as the rear view sees; faithful: the scan
        assert net.label_shape == ((75,) if rear else (50,))
    if experiment == "cpu":  # experiment=cpu_e6's schedule continued for 4 more epochs
        short = compose("train", ["experiment=cpu_e6", f"model={head}"])
        assert cfg.trainer.max_epochs == short.trainer.max_epochs + 4
        assert (cfg.model.module.step_size, cfg.model.module.gamma, cfg.data.dir) == (
            short.model.module.step_size, short.model.module.gamma, short.data.dir)
        assert cfg.model.module.channels_last and not short.model.module.channels_last
    if experiment == "cpu_onecycle":  # experiment=cpu's data and network, half the epochs
        long = compose("train", ["experiment=cpu", f"model={head}"])
        assert cfg.data.dir == long.data.dir and cfg.model.net == long.model.net
        assert cfg.trainer.max_epochs * 2 == long.trainer.max_epochs
        assert cfg.model.module.schedule == "onecycle" and long.model.module.schedule == "step"
    if experiment == "cpu_fast":  # cpu_onecycle in the host's faster precision, half the peak
        one = compose("train", ["experiment=cpu_onecycle", f"model={head}",
                                "model.module.precision=auto", "model.module.lr=5.0e-4"])
        assert all(cfg[k] == one[k] for k in ("model", "data", "trainer", "expert"))
    if experiment == "cpu_faithful":  # its row was trained on the 6-epoch schedule
        assert cfg.trainer.max_epochs == compose("train", ["experiment=cpu_e6"]).trainer.max_epochs
    if experiment == "paper":
        assert cfg.model.net.backbone == "resnet50" and height == 224
        assert cfg.trainer.precision == "16-mixed"


def test_bad_model_and_checkpoint_configs_are_clear(tmp_path, base_data):
    with pytest.raises(ConfigError, match="model"):
        build_net(compose("train", ["model.net.backbone=vgg"]))
    with pytest.raises(ConfigError, match="does not exist"):
        train(smoke_cfg(tmp_path, base_data, f"ckpt_path={tmp_path / 'nope.ckpt'}"))
    with pytest.raises(ConfigError, match="ckpt_path=last"):
        train(smoke_cfg(tmp_path, base_data, "ckpt_path=last"))


@pytest.mark.parametrize("head", HEADS)
def test_smoke_training_per_head(tmp_path, base_data, head):
    metrics, objects = train(smoke_cfg(tmp_path, base_data, f"model={head}"))
    assert np.isfinite(metrics["val/loss"]) and metrics["epoch"] == 2
    checkpoints = objects["checkpoints"]
    assert (checkpoints / "last.ckpt").is_file() and (checkpoints / "best.ckpt").is_file()
    events = list((checkpoints.parent / "tensorboard").glob("events.out.tfevents.*"))
    assert events and events[0].stat().st_size > 1000  # scalars and a prediction figure
    state = torch.load(checkpoints / "last.ckpt", map_location="cpu", weights_only=False)
    assert bool(state["state_dict"]["net.stats_ready"])  # normalisation travels with it
    assert (state["state_dict"]["net.label_std"] > 0).all()


class EpochLosses(L.Callback):
    """The mean training loss of each epoch."""

    def __init__(self) -> None:
        self.losses: list[float] = []

    def on_train_epoch_end(self, trainer, pl_module) -> None:
        self.losses.append(float(trainer.callback_metrics["train/loss"]))


def test_training_lowers_the_loss_on_a_fixed_tiny_set(tmp_path, base_data):
    """Overfitting three fixed batches (no augmentation, no DAgger): the loss falls to under
    a fifth of the first epoch's (Adam at a constant 1e-3)."""
    losses = EpochLosses()
    train(smoke_cfg(tmp_path, base_data, "debug=overfit", "trainer.max_epochs=12",
                    "trainer.limit_train_batches=null", "trainer.limit_val_batches=0",
                    "model.module.lr=1e-3", "model.module.gamma=1.0"),
          extra_callbacks=[losses])
    assert len(losses.losses) == 12 and np.isfinite(losses.losses).all()
    assert losses.losses[-1] < 0.2 * losses.losses[0], losses.losses


def test_dagger_adds_expert_labelled_shards_at_the_scheduled_share(tmp_path, base_data):
    cfg = smoke_cfg(tmp_path, base_data, "dagger.share.kind=constant", "dagger.share.start=0.5",
                    "profile=true")
    _, objects = train(cfg)
    datamodule = objects["datamodule"]
    # profile=true: the fit's time by phase; the phases are disjoint, so they sum to the wall
    profile = json.loads((Path(cfg.output_dir) / "profile.json").read_text())
    phases = profile["phases_s"]
    assert phases["DAgger collection"] > 0 and phases["optimiser steps"] > 0
    assert phases["validation"] > 0 and phases["checkpointing"] > 0
    assert phases["data generation"] >= 0 and phases["other"] >= 0
    assert sum(phases.values()) == pytest.approx(profile["wall_s"], rel=1e-6)
    assert profile["actions"]["dagger_collection"]["calls"] == 1  # one round, before epoch 1
    assert profile["actions"]["shard_index"]["calls"] == 2  # setup, then after DAgger
    manifest = read_manifest(Path(cfg.data.dir))
    dagger = [r for r in manifest.values() if r.round == 1]
    assert len(dagger) == 1 and dagger[0].frames > 0
    # the learner drove a share of the car-steps close to 1 - beta (beta = 0.5 in round 1)
    with h5py.File(Path(cfg.data.dir) / dagger[0].file) as f:
        driven = json.loads(f.attrs["driven"])
    steps = driven["learner"] + driven["expert"]
    assert steps >= 100
    assert abs(driven["learner"] / steps - 0.5) < 4 * np.sqrt(0.25 / steps)
    sampler = datamodule.last_sampler  # epoch 1
    assert sampler.dagger_fraction == pytest.approx(0.5, abs=0.01)
    picked = np.asarray(sampler.indices)
    assert np.isin(picked, datamodule.dagger_indices).mean() == pytest.approx(0.5, abs=0.01)
    # the DAgger frames carry the expert's labels, whoever drove
    expert = Expert.from_config(cfg)
    dataset = ShardDataset(cfg.data.dir, expert, rounds=[1])
    batch = dataset.batch(np.arange(len(dataset)), augment=False)
    with h5py.File(dataset.files[0], "r") as f:
        np.testing.assert_array_equal(batch["controls"], f["controls"][()])
    # each run aggregates its own learner's data: another run on the same shards collects
    # (and trains on) its own rounds, not these
    assert dagger[0].run == "smoke_rmp_s0" and dagger[0].file.startswith("dagger-smoke_rmp_s0-")
    other = smoke_cfg(tmp_path, base_data, "model=controls", name="run")
    _, again = train(other)
    runs = {r.run for r in read_manifest(Path(cfg.data.dir)).values() if r.round == 1}
    assert runs == {"smoke_rmp_s0", "smoke_controls_s0"}
    mine = again["datamodule"].train_set
    assert all("dagger-smoke_rmp" not in p.name for p in mine.files)


def test_schedules_and_cap():
    assert Schedule("constant", 0.3)(5) == 0.3
    linear = Schedule("linear", 0.0, 1.0, rounds=5)
    assert [linear(k) for k in (0, 2, 4, 9)] == [0.0, 0.5, 1.0, 1.0]
    assert Schedule("exponential", 1.0, 0.0, decay=0.5)(3) == 0.125
    growing = [Schedule("growing", 0.0, 0.6)(k) for k in range(4)]
    assert growing == sorted(growing) and growing[0] == pytest.approx(0.3)

    class R:
        def __init__(self, round_, frames, run=""):
            self.round, self.frames, self.run = round_, frames, run

    manifest = {f"{i}": R(i, 100) for i in (0, 1, 2, 3)}
    manifest["other"] = R(3, 100, "another_run")
    assert rounds_within_cap(manifest, None, 3) == [1, 2, 3]
    assert rounds_within_cap(manifest, None, 3, "another_run") == [3]
    assert rounds_within_cap(manifest, 250, 3) == [2, 3]
    assert rounds_within_cap(manifest, 250, 2) == [1, 2]


class Poison(L.Callback):
    """Sets a weight to NaN in the second epoch."""

    def on_train_batch_start(self, trainer, module, batch, batch_idx):
        if trainer.current_epoch == 1 and batch_idx == 1:
            with torch.no_grad():
                next(module.net.branches.parameters()).fill_(float("nan"))


def test_nan_loss_stops_with_a_clear_message_and_keeps_the_last_checkpoint(tmp_path, base_data):
    cfg = smoke_cfg(tmp_path, base_data, "dagger.enabled=false")
    with pytest.raises(NonFiniteLossError, match="epoch 1"):
        train(cfg, [Poison()])
    last = Path(cfg.output_dir) / "checkpoints" / "last.ckpt"
    state = torch.load(last, map_location="cpu", weights_only=False)
    assert state["epoch"] == 0
    assert all(torch.isfinite(v).all() for v in state["state_dict"].values()
               if v.is_floating_point())


@pytest.mark.slow  # two processes of the smoke run: about 50 s on 2 cores
def test_ddp_with_two_cpu_processes(tmp_path, base_data):
    data = tmp_path / "ddp_data"
    shutil.copytree(base_data, data)
    result = subprocess.run(
        [sys.executable, "train.py", "experiment=smoke", "trainer=ddp", f"data.dir={data}",
         f"paths.runs_dir={tmp_path / 'runs'}"], cwd=ROOT, capture_output=True, text=True,
        timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "trained smoke_rmp" in result.stdout
    runs = list((tmp_path / "runs" / "smoke_rmp").glob("*/checkpoints/last.ckpt"))
    assert len(runs) == 1
    assert any(r.round == 1 for r in read_manifest(data).values())  # DAgger on rank 0


def test_train_cli_reports_errors_in_one_line(tmp_path):
    result = subprocess.run([sys.executable, "train.py", "experiment=smoke", "ckpt_path=last",
                             f"paths.runs_dir={tmp_path}", f"data.dir={tmp_path / 'd'}"],
                            cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines()[-1].startswith("error: config key ckpt_path=last")


def test_lightning_events_print_once_and_without_vendor_tips():
    """Under a root handler (Hydra's job logging) a Lightning record prints once; tips never."""
    import io
    import logging

    from lightning.pytorch.utilities.rank_zero import rank_zero_info

    from neural_rmp.training.console import LIGHTNING_LOGGERS, quiet_lightning_logging

    saved = {n: (logging.getLogger(n).handlers[:], logging.getLogger(n).propagate)
             for n in LIGHTNING_LOGGERS}
    stream = io.StringIO()
    handler = logging.StreamHandler(stream)
    root = logging.getLogger()
    root.addHandler(handler)
    level = root.level
    root.setLevel(logging.INFO)
    try:
        quiet_lightning_logging()
        rank_zero_info("GPU available: False, used: False")
        rank_zero_info("💡 Tip: For seamless cloud logging, try installing a product")
        logging.getLogger("lightning.pytorch.callbacks").info("`Trainer.fit` stopped")
    finally:
        root.removeHandler(handler)
        root.setLevel(level)
        for name, (handlers, propagate) in saved.items():
            log = logging.getLogger(name)
            log.handlers[:] = handlers
            log.propagate = propagate
    lines = stream.getvalue().splitlines()
    assert lines.count("GPU available: False, used: False") == 1
    assert lines.count("`Trainer.fit` stopped") == 1
    assert not any("Tip" in line for line in lines)


def test_structured_rmp_head_trains_drives_and_exports(tmp_path, structured):
    """The rmp_obstacle head: the network regresses the obstacle RMPs (their own labels),
    DAgger's learner and the evaluation drive with it, and its ONNX export passes parity
    (controls through the structured solve)."""
    from neural_rmp.eval.closed_loop import evaluate

    cfg, net = structured["cfg"], structured["module"].net
    assert net.head == "rmp_obstacle" and net.label_key == "rmp_obstacle"
    assert np.isfinite(structured["metrics"]["val/loss"])
    manifest = read_manifest(Path(cfg.data.dir))
    assert any(r.round == 1 for r in manifest.values())  # the structured learner drove DAgger
    summary = structured["summary"]
    assert summary["parity_ok"] and summary["parity"]["controls_max_abs"] <= 1e-4
    eval_cfg = compose("evaluate", ["agent=rmp", f"ckpt={structured['ckpt']}",
                                    "spaces=[home_h1]", "episodes=2", "rollout.max_steps=30",
                                    "plot_episodes=0"])
    with open_dict(eval_cfg):
        eval_cfg.output_dir = str(tmp_path / "eval")
    rows = evaluate(eval_cfg)["spaces"]["home_h1"]["rows"]
    assert len(rows) == 2 and all(r["guarded_steps"] == 0 for r in rows)


def _export_cfg(tmp_path: Path, ckpt: Path):
    cfg = compose("export", [f"ckpt={ckpt}", f"out={tmp_path / 'structured.onnx'}",
                             "tensorrt.build=off"])
    with open_dict(cfg):
        cfg.output_dir = str(tmp_path)
    return cfg


def test_dagger_start_heading_is_read_and_checked():

    assert check_dagger(compose("train", []).dagger).start_heading == "uniform"
    params = check_dagger(compose("train", ["dagger.start_heading=behind"]).dagger)
    assert params.start_heading == "behind"
    with pytest.raises(ConfigError, match=r"dagger\.start_heading must be one of"):
        check_dagger(compose("train", ["dagger.start_heading=sideways"]).dagger)


def plain_and_switched(head: str, **switch):
    """The smoke network as a plain NavigationModule and as one with `switch` set (after
    on_fit_start), and a random batch for it."""
    import copy

    from neural_rmp.models.module import NavigationModule

    cfg = compose("train", ["experiment=smoke", f"model={head}"])
    torch.manual_seed(0)
    net = build_net(cfg)
    size = int(cfg.data.camera.height)
    batch = {"image": torch.randint(0, 256, (4, 3, size, size), dtype=torch.uint8),
             "waypoint": torch.randn(4, 2), "local_velocity": torch.randn(4, 2),
             "yaw_rate": torch.randn(4), net.label_key: torch.randn(4, *net.label_shape)}
    plain, switched = NavigationModule(net), NavigationModule(copy.deepcopy(net), **switch)
    switched.on_fit_start()
    return plain, switched, batch


def assert_same_loss_and_gradients(plain, switched, batch) -> None:
    losses = [module.losses(batch)["loss"] for module in (plain, switched)]
    for loss in losses:
        loss.backward()
    assert losses[1].detach().item() == pytest.approx(losses[0].detach().item(), rel=1e-5)
    grads = [(a.grad, b.grad) for a, b in zip(plain.net.parameters(), switched.net.parameters(),
                                              strict=True) if a.grad is not None]
    assert grads and all(torch.allclose(a, b, rtol=1e-3, atol=1e-5) for a, b in grads)


def test_channels_last_changes_the_layout_not_the_numbers():
    """model.module.channels_last: the same loss and gradients as the default layout (to float
    rounding), with the convolution weights held channels-last while fitting."""
    plain, fast, batch = plain_and_switched("rmp", channels_last=True)
    convs = [m.weight for m in fast.net.modules() if isinstance(m, torch.nn.Conv2d)]
    assert convs and all(w.is_contiguous(memory_format=torch.channels_last) and
                         not w.is_contiguous() for w in convs)
    assert_same_loss_and_gradients(plain, fast, batch)


@pytest.mark.slow  # about a minute of compiling on 2 cores
def test_compiled_fitting_matches_the_plain_network():
    """model.module.compile: the loss and gradients of the torch.compile'd forward equal the
    plain network's (to float rounding), and the state dict keeps the plain network's keys."""
    plain, compiled, batch = plain_and_switched("controls", compile=True)
    assert "compiled_net" in compiled.__dict__
    assert set(compiled.state_dict()) == set(plain.state_dict())
    assert_same_loss_and_gradients(plain, compiled, batch)


def test_smoke_training_with_channels_last(tmp_path, base_data):
    metrics, objects = train(smoke_cfg(tmp_path, base_data, "model.module.channels_last=true"))
    assert np.isfinite(metrics["val/loss"]) and (objects["checkpoints"] / "last.ckpt").is_file()


def test_full_circle_depth_head_trains_drives_and_exports(tmp_path, base_data):
    """The depth_all head regresses the scan and the expert's 25 rear
    beams (depth_all), DAgger's learner and the evaluation drive with all 75 bearings, and the
    export records them and passes parity; shards whose expert cast other rear beams, or an
    expert without them, are one clear error."""
    from omegaconf import open_dict

    from neural_rmp.deploy.export import export
    from neural_rmp.eval.closed_loop import evaluate
    from neural_rmp.runtime.model_file import read_metadata

    cfg = smoke_cfg(tmp_path, base_data, "model=depth_all")
    metrics, objects = train(cfg)
    net = objects["module"].net
    assert net.label_key == "depth_all" and net.label_shape == (75,)
    assert np.isfinite(metrics["val/loss"])
    assert any(r.round == 1 for r in read_manifest(Path(cfg.data.dir)).values())
    ckpt = objects["checkpoints"] / "last.ckpt"
    summary = export(_export_cfg(tmp_path, ckpt))
    assert summary["parity_ok"] and summary["parity"]["controls_max_abs"] <= 1e-4
    angles = np.asarray(json.loads(read_metadata(tmp_path / "structured.onnx")["laser_angles"]))
    np.testing.assert_allclose(np.diff(angles), np.deg2rad(4.8), atol=1e-12)  # 360° evenly
    assert len(angles) == 75
    eval_cfg = compose("evaluate", ["agent=depth", f"ckpt={ckpt}", "spaces=[home_h1]",
                                    "episodes=2", "rollout.max_steps=30", "plot_episodes=0"])
    with open_dict(eval_cfg):
        eval_cfg.output_dir = str(tmp_path / "eval")
    assert len(evaluate(eval_cfg)["spaces"]["home_h1"]["rows"]) == 2
    from neural_rmp.eval.fit import fit_report

    assert set(fit_report(ckpt, frames=64)["r2"]) == {"depth_all", "laser", "rear"}
    with pytest.raises(ShardError, match=r"rear_beams=25.*needs .*rear_beams=20"):
        train(smoke_cfg(tmp_path, base_data, "model=depth_all", "expert.rear_beams=20",
                        name="other_beams"))
    with pytest.raises(ConfigError, match=r"depth_all label needs expert.rear_sensing=map"):
        train(smoke_cfg(tmp_path, base_data, "model=depth_all", "expert.rear_sensing=none",
                        name="no_rear"))
