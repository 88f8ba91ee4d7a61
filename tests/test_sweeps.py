"""Sweeps: train.py returns ``optimized_metric``; the Optuna search runs and writes its results;
sweep directories are named by their overrides; the SLURM launcher config composes."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from hydra import compose as hydra_compose
from hydra import initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.utils import get_class

from neural_rmp.config import ConfigError, compose, config_dir
from neural_rmp.training.run import optimized_value

ROOT = Path(__file__).resolve().parents[1]


def test_optuna_search_runs_and_returns_the_optimized_metric(checkpoints, tmp_path):
    data = tmp_path / "data"
    shutil.copytree(checkpoints["data"], data, ignore=shutil.ignore_patterns("dagger-*"))
    runs = tmp_path / "runs"
    result = subprocess.run(
        [sys.executable, "train.py", "-m", "hparams_search=optuna", "experiment=smoke",
         "hydra.sweeper.n_trials=2", f"data.dir={data}", f"paths.runs_dir={runs}"],
        cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stderr[-3000:]
    [study] = list((runs / "optuna" / "smoke_rmp").iterdir())
    results = yaml.safe_load((study / "optimization_results.yaml").read_text())
    trials = sorted(p for p in study.iterdir() if p.is_dir() and not p.name.startswith("."))
    assert len(trials) == 2
    losses = {}
    for trial in trials:
        # named by the sampled overrides, without paths
        assert "model.module.lr=" in trial.name and "data.loader.batch_size=" in trial.name
        assert str(tmp_path) not in trial.name
        metrics = json.loads((trial / "metrics.json").read_text())["metrics"]
        losses[trial.name] = metrics["val/loss"]
    # the best value is the smaller of the values train.py returned (each trial's val/loss)
    assert results["best_value"] == pytest.approx(min(losses.values()), rel=1e-6)
    best = min(losses, key=losses.get)
    assert f"model.module.lr={results['best_params']['model.module.lr']}" in best
    # each trial collected its own DAgger round
    dagger = sorted(p.name.split("-")[1] for p in data.glob("dagger-*.h5"))
    assert set(dagger) == {"smoke_rmp_s0_trial0", "smoke_rmp_s0_trial1"}


def test_optimized_metric_must_be_a_metric_of_the_run():
    cfg = compose("train", ["experiment=smoke"])
    assert optimized_value(cfg, {"val/loss": 2.5, "epoch": 1}) == 2.5
    cfg.optimized_metric = None
    assert optimized_value(cfg, {"val/loss": 2.5}) is None
    cfg.optimized_metric = "val/nope"
    with pytest.raises(ConfigError, match=r"optimized_metric=val/nope .*there are: epoch, "
                                          r"val/loss"):
        optimized_value(cfg, {"val/loss": 2.5, "epoch": 1})


@pytest.mark.parametrize("app", ["train", "generate"])
def test_slurm_launcher_config_composes_for_training_and_generation(app):
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = hydra_compose(config_name=app, overrides=["hydra/launcher=slurm",
                                                        "hydra.launcher.partition=gpu"],
                            return_hydra_config=True)
    GlobalHydra.instance().clear()
    launcher = cfg.hydra.launcher
    assert get_class(launcher._target_).__name__ == "SlurmLauncher"
    assert launcher.partition == "gpu" and launcher.gpus_per_node == 1
    assert launcher.timeout_min == 720 and launcher.cpus_per_task == 8
