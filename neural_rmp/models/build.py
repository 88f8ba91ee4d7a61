"""The network built from its config (``model.net`` and the vehicle's control points)."""

from __future__ import annotations

from hydra.utils import instantiate
from omegaconf import DictConfig

from neural_rmp.camera_views import camera_views
from neural_rmp.config import ConfigError
from neural_rmp.models.network import NavigationNet
from neural_rmp.rmp.vehicle import Vehicle


def view_count(cfg: DictConfig) -> int:
    """How many camera views ``cfg.data.camera`` sets side by side (1 without ``views``)."""
    return len(camera_views(cfg.get("data", {}).get("camera", {}) or {}))


def build_net(cfg: DictConfig) -> NavigationNet:
    """The network of ``cfg.model.net`` (its ``_target_``) for the control points of
    ``cfg.vehicle`` and the camera views of ``cfg.data.camera``; a config that cannot be built
    is one ConfigError naming the group."""
    vehicle = Vehicle.from_config(cfg.vehicle)
    try:
        return instantiate(cfg.model.net, points=vehicle.num_points,
                           inputs=tuple(cfg.model.net.inputs), widths=tuple(cfg.model.net.widths),
                           views=view_count(cfg))
    except Exception as exc:
        cause = exc.__cause__ or exc
        raise ConfigError(f"config group model ({cfg.model.name}): {cause}") from None
