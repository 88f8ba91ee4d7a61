"""Loading a trained network from a Lightning checkpoint, with one clear error per problem.

A checkpoint written by ``train.py`` carries the run's resolved config (``neural_rmp_config``,
added by :class:`neural_rmp.models.module.NavigationModule`); older ones are read with the
``config.yaml`` of their run directory (``RUN/checkpoints/x.ckpt`` → ``RUN/config.yaml``).
The network is rebuilt from the config's ``model`` and ``vehicle`` nodes and gets the saved
weights and normalisation statistics; pretrained backbone files are not needed again.

A checkpoint is data: it is read with ``torch.load(weights_only=True)``, which unpickles only
tensors, numbers, strings and containers, so a file crafted to run code when unpickled is
refused before anything in it runs (:func:`read_checkpoint`).
"""

from __future__ import annotations

import pickle
import re
from dataclasses import dataclass
from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf

from neural_rmp.config import one_line
from neural_rmp.limits import UnsafeYAML, load_yaml
from neural_rmp.models.build import build_net
from neural_rmp.models.network import NavigationNet

CONFIG_KEY = "neural_rmp_config"


class CheckpointError(ValueError):
    """A checkpoint that cannot be used; the message names the file."""


@dataclass
class LoadedNetwork:
    net: NavigationNet
    cfg: DictConfig          # the training run's config
    path: Path
    epoch: int
    global_step: int


def _run_config(path: Path, checkpoint: dict) -> DictConfig:
    if CONFIG_KEY in checkpoint:
        return OmegaConf.create(checkpoint[CONFIG_KEY])
    beside = path.parent.parent / "config.yaml"
    if beside.is_file():
        try:
            return OmegaConf.create(load_yaml(beside.read_bytes(), str(beside)))
        except UnsafeYAML as exc:
            raise CheckpointError(str(exc)) from None
    raise CheckpointError(f"{path}: holds no training config and there is no {beside}")


def read_checkpoint(path: str | Path) -> dict:
    """The contents of checkpoint ``path``, read as data: ``torch.load`` in its weights-only
    mode (tensors, numbers, strings and plain containers; nothing in the file runs) with the
    tensors memory-mapped from the file, so a storage can never claim more memory than the
    file holds. A file that asks for anything else is refused, naming what it asked for."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: checkpoint does not exist")
    try:
        checkpoint = torch.load(path, map_location="cpu", weights_only=True, mmap=True)
    except pickle.UnpicklingError as exc:
        asked = re.search(r"GLOBAL ([\w.]+)", str(exc))
        what = f"the global {asked.group(1)}" if asked else "an object that is not data"
        raise CheckpointError(f"{path}: refused: it asks to load {what}, which a checkpoint "
                              "of train.py never holds (only weights, numbers, strings and "
                              "containers are read; nothing in the file ran)") from None
    except Exception as exc:  # truncated, not a torch file, …
        raise CheckpointError(f"{path}: not a readable checkpoint ({type(exc).__name__}: "
                              f"{one_line(exc)})") from None
    if not isinstance(checkpoint, dict) or "state_dict" not in checkpoint:
        raise CheckpointError(f"{path}: not a Lightning checkpoint (no state_dict)")
    return checkpoint


def load_network(path: str | Path, device: str | torch.device = "cpu") -> LoadedNetwork:
    """The trained network of checkpoint ``path`` in eval mode on ``device``."""
    path = Path(path)
    checkpoint = read_checkpoint(path)
    cfg = _run_config(path, checkpoint)
    OmegaConf.set_struct(cfg, False)
    cfg.model.net.weights = None  # the saved weights replace any pretrained file
    try:
        net = build_net(cfg)
    except Exception as exc:
        raise CheckpointError(f"{path}: its model config cannot be built ({exc})") from None
    state = {k[len("net."):]: v for k, v in checkpoint["state_dict"].items()
             if k.startswith("net.")}
    try:
        net.load_state_dict(state)
    except RuntimeError as exc:
        first = str(exc).strip().splitlines()[0]
        raise CheckpointError(f"{path}: weights do not fit its model config ({first})") from None
    if not bool(net.stats_ready):
        raise CheckpointError(f"{path}: the network has no normalisation statistics "
                              "(saved before training started)")
    bad = [name for name, t in net.state_dict().items()
           if t.is_floating_point() and not torch.isfinite(t).all()]
    if bad:
        raise CheckpointError(f"{path}: non-finite values in {', '.join(bad[:3])}")
    return LoadedNetwork(net.to(device).eval(), cfg, path, int(checkpoint.get("epoch", -1)),
                         int(checkpoint.get("global_step", -1)))
