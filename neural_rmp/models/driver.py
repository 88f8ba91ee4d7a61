"""One way to build a learned driver: a trained network — a ``train.py`` checkpoint, an
exported ``.onnx`` file, or a live network with its training config — opened once
(:func:`open_network`) and turned into a :class:`~neural_rmp.agents.learned.LearnedAgent` for
an expert (:func:`learned_driver`), every option an argument. DAgger, the training-time
driving check, ``evaluate.py`` and its films all drive through it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from neural_rmp import heads
from neural_rmp.agents.expert_agent import ExpertAgent
from neural_rmp.agents.learned import LearnedAgent, Predictor
from neural_rmp.models.build import depth_angles
from neural_rmp.models.checkpoint import load_network
from neural_rmp.models.network import NavigationNet
from neural_rmp.models.predictor import TorchPredictor
from neural_rmp.rmp.expert import Expert
from neural_rmp.runtime.model_file import read_metadata
from neural_rmp.runtime.predictors import OnnxPredictor


@dataclass(frozen=True)
class DriverNetwork:
    """A trained network ready to drive: its predictor (numpy batch → label units), its head,
    the config it was trained with and where it came from."""

    predictor: Predictor
    spec: heads.HeadSpec
    cfg: DictConfig
    source: str


def open_network(source: str | Path | NavigationNet, cfg: DictConfig | None = None,
                 device: str = "cpu", threads: int = 1) -> DriverNetwork:
    """A checkpoint (read as data, :func:`~neural_rmp.models.checkpoint.load_network`), an
    exported ``.onnx`` file (onnxruntime on ``threads`` CPU threads) or a live network (``cfg``:
    its training config). CheckpointError / ExportError name a file that cannot be read."""
    if isinstance(source, NavigationNet):
        if cfg is None:
            raise ValueError("a live network needs its training config (cfg=)")
        return DriverNetwork(TorchPredictor(source, device), source.spec, cfg, "a live network")
    path = str(source)
    if path.endswith(".onnx"):
        meta = read_metadata(path)
        stored = OmegaConf.create(meta["config"])
        return DriverNetwork(OnnxPredictor(Path(path), int(threads)),
                             heads.from_file(meta["head"], stored), stored, path)
    loaded = load_network(path, device)
    return DriverNetwork(TorchPredictor(loaded.net, device), loaded.net.spec, loaded.cfg, path)


def learned_driver(network: DriverNetwork, expert: Expert, dt: float, metric: str = "raw",
                   escape: ExpertAgent | None = None,
                   brake_guard: float | None = None, obstacle_rmps: float | None = None,
                   sensor: ExpertAgent | None = None) -> LearnedAgent:
    """``network`` driving with ``expert`` (its solve, extra RMPs and vehicle) at control
    period ``dt`` s; ``metric``: raw | psd (per-point RMP heads); ``escape``: an expert agent
    whose deadlock escape waypoint the network is handed (None: the paper's protocol);
    ``brake_guard`` m/s²: the forward speed capped by the laser scan ahead (None: off);
    ``obstacle_rmps`` w and ``sensor``: the sensed obstacles' RMPs combined with a per-point
    RMP head's prediction (:class:`~neural_rmp.agents.learned.LearnedAgent`; None: off)."""
    return LearnedAgent(network.predictor, network.spec, expert, depth_angles(network.cfg),
                        expert.vehicle.laser_mount, metric=metric, dt=dt, escape=escape,
                        brake_guard=brake_guard, obstacle_rmps=obstacle_rmps, sensor=sensor)
