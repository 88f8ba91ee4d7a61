"""The network built from its config (``model.net`` and the vehicle's control points)."""

from __future__ import annotations

import numpy as np
from hydra.utils import instantiate
from omegaconf import DictConfig

from neural_rmp import heads
from neural_rmp.camera_views import camera_views
from neural_rmp.config import ConfigError
from neural_rmp.models.network import NavigationNet
from neural_rmp.rmp.vehicle import Vehicle
from neural_rmp.sim.world.sensors import LaserParams


def view_count(cfg: DictConfig) -> int:
    """How many camera views ``cfg.data.camera`` sets side by side (1 without ``views``)."""
    return len(camera_views(cfg.get("data", {}).get("camera", {}) or {}))


def depth_angles(cfg: DictConfig) -> np.ndarray:
    """Bearings (rad, robot frame) of a range head's outputs under ``cfg``: the laser's beams,
    then for a head with rear beams (``depth_all``) the ``expert.rear_beams`` that continue
    them through the laser's blind sector (where an expert with ``rear_sensing=map`` casts
    them)."""
    laser = LaserParams(**cfg.laser)
    if not heads.from_config(cfg).rear_beams:
        return laser.angles
    return laser.angles_with_blind_sector(int(cfg.expert.rear_beams))


def build_net(cfg: DictConfig) -> NavigationNet:
    """The network of ``cfg.model.net`` (its ``_target_``) for the control points of
    ``cfg.vehicle``, the camera views of ``cfg.data.camera`` and the beams of
    :func:`depth_angles`; a config that cannot be built is one ConfigError naming the group."""
    vehicle = Vehicle.from_config(cfg.vehicle)
    try:
        return instantiate(cfg.model.net, points=vehicle.num_points,
                           inputs=tuple(cfg.model.net.inputs), widths=tuple(cfg.model.net.widths),
                           views=view_count(cfg), beams=len(depth_angles(cfg)))
    except Exception as exc:
        cause = exc.__cause__ or exc
        raise ConfigError(f"config group model ({cfg.model.name}): {cause}") from None
