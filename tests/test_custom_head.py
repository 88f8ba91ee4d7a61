"""A head of one's own, defined here and nowhere in the package: it predicts the speed the
expert's command reaches one period on and the steering rate, and decodes the speed back into
an acceleration. Registered in this process, it trains, drives in closed loop and exports with
parity through the same functions the commands run; named as an entry point of an installed
distribution, the ``evaluate.py`` command itself finds and drives it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import open_dict

from neural_rmp import heads
from neural_rmp.config import ConfigError, compose

ROOT = Path(__file__).resolve().parents[1]
PERIOD = 0.1  # s: the rollout's control period the speed target looks ahead by


def speed_label(inputs: heads.LabelInputs) -> np.ndarray:
    """[speed after one period m/s, ψ̇ rad/s] of the expert's command."""
    speed = inputs.batch["local_velocity"][:, 0]
    accel, steering_rate = inputs.decision.controls[:, 0], inputs.decision.controls[:, 1]
    return np.stack((speed + PERIOD * accel, steering_rate), -1)


def speed_command(inputs: heads.CommandInputs, predicted: np.ndarray) -> np.ndarray:
    """The acceleration that reaches the predicted speed in one period, and the steering rate,
    within the vehicle's limits."""
    accel = (predicted[:, 0] - inputs.local_velocity[:, 0]) / PERIOD
    controls = np.stack((accel, predicted[:, 1]), -1)
    return inputs.expert.limit_controls(controls, inputs.local_velocity[..., 0], inputs.yaw_rate)


SPEED_HEAD = heads.HeadSpec(
    name="speed_steer", agent="speed_steer", label_shape=lambda points, beams: (2,),
    branch_sizes=lambda points, beams: (1, 1), make_label=speed_label, command=speed_command,
    components=(heads.Component("speed", 0, 1, weight=2.0),
                heads.Component("steering_rate", 1, 2)),
    figure="bars", fit_names=("speed", "steering_rate"),
    description="the speed one period on and the steering rate")


def entry_point() -> heads.HeadSpec:
    """What the test distribution's entry point names."""
    return SPEED_HEAD


@pytest.fixture
def speed_head():
    heads.register(SPEED_HEAD, replace=True)
    yield SPEED_HEAD
    heads.unregister(SPEED_HEAD.name)


@pytest.fixture
def trained(speed_head, checkpoints, tmp_path) -> dict:
    """The smoke training of the speed head (1 epoch, no DAgger) on the tests' tiny data."""
    from neural_rmp.training.run import train

    cfg = compose("train", ["experiment=smoke", "model.net.head=speed_steer",
                            f"data.dir={checkpoints['data']}", f"paths.runs_dir={tmp_path}",
                            "trainer.max_epochs=1", "dagger=off", "name=speed"])
    with open_dict(cfg):
        cfg.output_dir = str(tmp_path / "speed")
    metrics, objects = train(cfg)
    return {"metrics": metrics, **objects, "ckpt": objects["checkpoints"] / "last.ckpt"}


def test_a_head_defined_here_trains_drives_and_exports(trained, tmp_path):
    from neural_rmp.deploy.export import export
    from neural_rmp.eval.closed_loop import evaluate
    from neural_rmp.eval.fit import fit_report
    from neural_rmp.runtime.controller import Controller

    objects, ckpt = trained, trained["ckpt"]
    net = objects["module"].net
    assert net.head == "speed_steer" and net.label_shape == (2,)
    assert np.isfinite(trained["metrics"]["val/loss"])

    # the loss weighs the speed twice: the logged parts add up with those weights
    batch = next(iter(objects["datamodule"].val_dataloader()))
    with torch.no_grad():
        parts = objects["module"].losses(batch)
    np.testing.assert_allclose(float(parts["loss"]),
                               2.0 * float(parts["speed"]) + float(parts["steering_rate"]),
                               rtol=1e-5)
    # its label is the expert's command one period on, as the spec says
    labelled = batch["speed_steer"].numpy()
    np.testing.assert_allclose(labelled[:, 0], batch["local_velocity"][:, 0].numpy()
                               + PERIOD * batch["controls"][:, 0].numpy(), rtol=1e-5, atol=1e-6)
    assert set(fit_report(ckpt, frames=32)["r2"]) == {"speed", "steering_rate"}

    eval_cfg = compose("evaluate", ["agent=learned", f"ckpt={ckpt}", "spaces=[home_h1]",
                                    "episodes=2", "rollout.max_steps=30", "plot_episodes=0",
                                    "n_jobs=1", f"output_dir={tmp_path / 'eval'}"])
    rows = evaluate(eval_cfg)["spaces"]["home_h1"]["rows"]
    assert len(rows) == 2 and all(r["travelled_m"] > 0 for r in rows)

    onnx = tmp_path / "speed.onnx"
    summary = export(compose("export", [f"ckpt={ckpt}", f"out={onnx}"]))
    assert summary["parity_ok"] and summary["parity"]["controls_max_abs"] <= 1e-4
    controller = Controller.from_file(onnx)
    assert controller.spec is SPEED_HEAD
    predicted = np.array([[0.35, 0.1]])
    np.testing.assert_allclose(controller.controls(predicted, 0.2, 0.0, 0.0, [[1.0, 0.0]]),
                               [[1.5, 0.1]], atol=1e-9)  # (0.35 − 0.2) / 0.1 m/s²


def test_the_evaluate_command_finds_an_installed_head(trained, tmp_path):
    """An entry point of group neural_rmp.heads in an installed distribution's metadata: the
    ``evaluate.py`` command, a fresh process, registers it and drives the checkpoint; without
    it the head is unknown, one error naming it."""
    from neural_rmp.eval.closed_loop import load_learned

    ckpt = trained["ckpt"]
    site = tmp_path / "site"
    dist = site / "speed_head_plugin-0.1.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: speed-head-plugin\n"
                                   "Version: 0.1\n")
    (dist / "entry_points.txt").write_text(
        "[neural_rmp.heads]\nspeed_steer = tests.test_custom_head:entry_point\n")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), str(ROOT)])}
    out = tmp_path / "eval"
    run = subprocess.run([sys.executable, str(ROOT / "evaluate.py"), "agent=learned",
                          f"ckpt={ckpt}", "spaces=[home_h1]", "episodes=1",
                          "rollout.max_steps=20", "plot_episodes=0", "n_jobs=1",
                          f"hydra.run.dir={out}"], cwd=ROOT, env=env, capture_output=True,
                         text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    metrics = json.loads((out / "metrics.json").read_text())
    assert len(metrics["spaces"]["home_h1"]["rows"]) == 1
    heads.unregister(SPEED_HEAD.name)
    with pytest.raises(ConfigError, match=r"unknown head 'speed_steer'"):
        load_learned(compose("evaluate", ["agent=learned", f"ckpt={ckpt}"]), str(ckpt))
