"""TensorBoard that shows driving, read back with TensorBoard's own event reader: closed-loop
outcomes per epoch (the same as evaluate.py on the same episodes), DAgger's scalars per round
(the same as its shards record), the whole config as hparams with the final metrics, and an
evaluation logged into the run."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import h5py
import pytest
import torch
from omegaconf import open_dict
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
from tensorboard.plugins.hparams import plugin_data_pb2

from neural_rmp.config import ConfigError, compose
from neural_rmp.eval.closed_loop import evaluate
from neural_rmp.training.driving import ClosedLoopCallback
from neural_rmp.training.run import train

OUTCOME_TAGS = [f"closed_loop/{o}_pct" for o in ("reached", "collision", "stuck", "timeout")]


def events(directory: Path) -> EventAccumulator:
    board = EventAccumulator(str(directory), size_guidance={"scalars": 0, "tensors": 0})
    board.Reload()
    return board


@pytest.fixture(scope="module")
def run(checkpoints, tmp_path_factory) -> dict:
    """A smoke training with the closed-loop check on and one DAgger round."""
    root = tmp_path_factory.mktemp("tb")
    data = root / "data"
    shutil.copytree(checkpoints["data"], data, ignore=shutil.ignore_patterns("dagger-*"))
    cfg = compose("train", ["experiment=smoke", f"data.dir={data}",
                            f"paths.runs_dir={root / 'runs'}",
                            "callbacks.closed_loop.enabled=true",
                            "callbacks.closed_loop.max_steps=150",
                            "callbacks.epoch_checkpoints.every_n_epochs=1"])
    with open_dict(cfg):
        cfg.output_dir = str(root / "runs" / "smoke")
    metrics, _ = train(cfg)
    return {"cfg": cfg, "metrics": metrics, "dir": Path(cfg.output_dir), "data": data,
            "root": root}


def test_closed_loop_outcomes_per_epoch_match_evaluate(run):
    board = events(run["dir"] / "tensorboard")
    assert set(OUTCOME_TAGS) <= set(board.Tags()["scalars"])
    per_tag = {t: [e.value for e in board.Scalars(t)] for t in OUTCOME_TAGS}
    epochs = int(run["cfg"].trainer.max_epochs)
    assert all(len(v) == epochs for v in per_tag.values())  # one value per epoch
    for k in range(epochs):
        assert sum(v[k] for v in per_tag.values()) == pytest.approx(100.0)
    # the last epoch's numbers are what evaluate.py gives for that network on the same episodes
    cl = run["cfg"].callbacks.closed_loop
    cfg = compose("evaluate", ["agent=rmp", f"ckpt={run['dir'] / 'checkpoints' / 'last.ckpt'}",
                               f"spaces=[{cl.spaces[0]}]", f"episodes={cl.episodes_per_space}",
                               f"seed={cl.seed}", f"rollout.max_steps={cl.max_steps}",
                               "plot_episodes=0"])
    with open_dict(cfg):
        cfg.output_dir = str(run["root"] / "eval")
    mean = evaluate(cfg)["mean"]
    for outcome in ("reached", "collision", "stuck", "timeout"):
        assert per_tag[f"closed_loop/{outcome}_pct"][-1] == pytest.approx(100 * mean[outcome])
    assert run["metrics"]["closed_loop/episodes"] == cl.episodes_per_space


def test_epoch_checkpoints_keep_every_epoch_and_are_off_by_default(run, checkpoints):
    epochs = int(run["cfg"].trainer.max_epochs)
    kept = sorted(p.name for p in (run["dir"] / "checkpoints").glob("epoch_*.ckpt"))
    assert kept == [f"epoch_{e}.ckpt" for e in range(epochs)]
    states = [torch.load(run["dir"] / "checkpoints" / name, map_location="cpu",
                         weights_only=False) for name in (kept[-1], "last.ckpt")]
    assert [s["epoch"] for s in states] == [epochs - 1, epochs - 1]
    for key, value in states[1]["state_dict"].items():
        assert torch.equal(states[0]["state_dict"][key], value), key
    first = torch.load(run["dir"] / "checkpoints" / kept[0], map_location="cpu",
                       weights_only=False)
    assert first["epoch"] == 0
    assert any(not torch.equal(first["state_dict"][k], v)
               for k, v in states[1]["state_dict"].items())
    # the default config keeps only best.ckpt and last.ckpt
    assert not list(checkpoints["rmp"].parent.glob("epoch_*.ckpt"))


def test_dagger_scalars_per_round_are_what_the_shards_record(run):
    board = events(run["dir"] / "tensorboard")
    scalar = {t: [e.value for e in board.Scalars(t)] for t in board.Tags()["scalars"]
              if t.startswith("dagger/")}
    assert scalar["dagger/round"] == [1.0]  # smoke: DAgger from the second of two epochs
    assert scalar["dagger/beta"] == [pytest.approx(0.5)]  # the schedule's first β
    learner = expert = episodes = 0
    for shard in run["data"].glob("dagger-*_r01_*.h5"):
        with h5py.File(shard, "r") as f:
            driven = json.loads(f.attrs["driven"])
            learner, expert = learner + driven["learner"], expert + driven["expert"]
            episodes += sum(json.loads(f.attrs["outcomes"]).values())
    assert learner + expert > 0
    assert scalar["dagger/learner_steps"] == [learner]
    assert scalar["dagger/expert_steps"] == [expert]
    assert scalar["dagger/learner_step_share"][0] == pytest.approx(learner / (learner + expert))
    assert scalar["dagger/episodes"] == [episodes]
    assert 0 < scalar["dagger/share"][0] <= 1


def test_hparams_hold_the_whole_config_and_the_final_metrics(run):
    board = events(run["dir"] / "tensorboard")
    content = board.PluginTagToContent("hparams")
    start = plugin_data_pb2.HParamsPluginData.FromString(
        content["_hparams_/session_start_info"]).session_start_info
    hparams = dict(start.hparams)
    cfg = run["cfg"]
    assert len(hparams) > 150
    assert hparams["model.module.lr"].number_value == pytest.approx(cfg.model.module.lr)
    assert hparams["model.net.backbone"].string_value == cfg.model.net.backbone
    assert hparams["dagger.beta.kind"].string_value == cfg.dagger.beta.kind
    final = [e.value for e in board.Scalars("final/val/loss")]
    assert final == [pytest.approx(run["metrics"]["val/loss"])]


def test_evaluation_logged_into_the_run(run):
    cfg = compose("evaluate", ["agent=rmp", f"ckpt={run['dir'] / 'checkpoints' / 'last.ckpt'}",
                               "spaces=[home_h1]", "episodes=2", "rollout.max_steps=30",
                               "plot_episodes=0", "log_to_run=true"])
    with open_dict(cfg):
        cfg.output_dir = str(run["root"] / "eval_logged")
    mean = evaluate(cfg)["mean"]
    board = events(run["dir"] / "tensorboard")
    tag = "evaluate/home_h1_2ep_seed0/mean/reached_pct"
    assert [e.value for e in board.Scalars(tag)] == [pytest.approx(100 * mean["reached"])]
    assert "evaluate/home_h1_2ep_seed0/table/text_summary" in board.Tags()["tensors"]
    # a checkpoint outside a run directory is refused before any episode
    loose = run["root"] / "loose.ckpt"
    shutil.copy(run["dir"] / "checkpoints" / "last.ckpt", loose)
    cfg.ckpt = str(loose)
    with pytest.raises(ConfigError, match=r"log_to_run: .*loose\.ckpt is not a checkpoint inside"):
        evaluate(cfg)


def test_the_closed_loop_check_never_drives_holdout_spaces():
    cfg = compose("train", ["experiment=smoke"])
    with pytest.raises(ConfigError, match="holdout spaces"):
        ClosedLoopCallback(spaces=["home_01", "home_h1"]).spaces_of(cfg)
