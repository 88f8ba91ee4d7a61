"""Shared fixtures: composed configs and experts for the two vehicles."""

from __future__ import annotations

import os

import numpy as np
import pytest

from neural_rmp.agents.behaviour import ExpertBehaviour
from neural_rmp.config import compose
from neural_rmp.data.generate import generate
from neural_rmp.rmp import Expert

HEADS = ("rmp", "depth", "controls")


def pytest_configure(config) -> None:
    """Under pytest-xdist each worker gets its share of the cores as torch threads, so the
    workers of ``-n auto`` do not oversubscribe the machine."""
    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    if workers > 1:
        import torch

        torch.set_num_threads(max(1, (os.cpu_count() or 1) // workers))


def make_expert(*overrides: str) -> Expert:
    """An expert from the project's own config with Hydra overrides."""
    return Expert.from_config(compose("main", list(overrides)))


def make_behaviour(*overrides: str) -> ExpertBehaviour:
    """The expert agent's behaviour from the project's own config with Hydra overrides."""
    return ExpertBehaviour.from_config(compose("main", list(overrides)).expert)


@pytest.fixture(scope="session")
def base_data(tmp_path_factory):
    """The smoke experiment's expert data, generated once per test session (tests copy it
    before writing: ``tests.test_train.smoke_cfg``)."""
    directory = tmp_path_factory.mktemp("smoke_data")
    generate(compose("train", ["experiment=smoke", f"data.dir={directory}"]))
    return directory


@pytest.fixture(scope="session")
def reference_expert() -> Expert:
    return make_expert("expert=reference", "vehicle=minirccar")


@pytest.fixture(scope="session")
def exact_expert() -> Expert:
    return make_expert("expert=reference", "expert.jacobian=exact")


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def checkpoints(tmp_path_factory) -> dict:
    """One smoke training run per head (tiny data, 1 epoch, no DAgger): {head: last.ckpt,
    head_module: the trained LightningModule, "data": the shards}."""
    from omegaconf import open_dict

    from neural_rmp.data.generate import generate
    from neural_rmp.training.run import train

    root = tmp_path_factory.mktemp("agents")
    generate(compose("train", ["experiment=smoke", f"data.dir={root / 'data'}"]))
    out = {"data": root / "data"}
    for head in HEADS:
        cfg = compose("train", ["experiment=smoke", f"model={head}", f"data.dir={root / 'data'}",
                                f"paths.runs_dir={root / 'runs'}", "trainer.max_epochs=1",
                                "dagger=off"])
        with open_dict(cfg):
            cfg.output_dir = str(root / "runs" / head)
        _, objects = train(cfg)
        out[head] = objects["checkpoints"] / "last.ckpt"
        out[f"{head}_module"] = objects["module"]
    return out


@pytest.fixture(scope="session")
def structured(tmp_path_factory) -> dict:
    """A smoke run of the structured rmp head (rmp_obstacle, log metric; 2 epochs with a
    DAgger round) and its ONNX export with parity: {cfg, metrics, module, ckpt, onnx,
    summary}. Its goal and heading RMPs are closed-form, so even this smoke network drives
    toward a goal."""
    from omegaconf import open_dict

    from neural_rmp.data.generate import generate
    from neural_rmp.deploy.export import export
    from neural_rmp.training.run import train

    root = tmp_path_factory.mktemp("structured")
    overrides = ["experiment=smoke", f"data.dir={root / 'data'}",
                 f"paths.runs_dir={root / 'runs'}", "model=rmp_obstacle",
                 "model.net.metric=log"]
    generate(compose("train", overrides))
    cfg = compose("train", overrides)
    with open_dict(cfg):
        cfg.output_dir = str(root / "runs" / "structured")
    metrics, objects = train(cfg)
    ckpt = objects["checkpoints"] / "last.ckpt"
    export_cfg = compose("export", [f"ckpt={ckpt}", f"out={root / 'structured.onnx'}",
                                    "tensorrt.build=off"])
    with open_dict(export_cfg):
        export_cfg.output_dir = str(root)
    summary = export(export_cfg)
    return {"cfg": cfg, "metrics": metrics, "module": objects["module"], "ckpt": ckpt,
            "onnx": root / "structured.onnx", "summary": summary}


@pytest.fixture(scope="session")
def exported(checkpoints, tmp_path_factory):
    """The smoke rmp checkpoint exported to ONNX (no TensorRT, no parity frames)."""
    from omegaconf import open_dict

    from neural_rmp.deploy.export import export

    out = tmp_path_factory.mktemp("exported")
    cfg = compose("export", [f"ckpt={checkpoints['rmp']}", f"out={out / 'rmp.onnx'}",
                             "tensorrt.build=off", "parity.frames=0"])
    with open_dict(cfg):
        cfg.output_dir = str(out)
    export(cfg)
    return out / "rmp.onnx"
