"""The paper's randomisation of training samples (REFERENCE.md §8), per sample and seeded.

Velocity: with probability ``velocity_probability`` the local velocity (vx, vy) is scaled by
U(velocity_scale) and rotated by U(velocity_rotation) rad (the speed input follows its new x).
Waypoint: with probability ``waypoint_probability`` rotated about the robot by
U(waypoint_rotation) rad. Image: with probability ``image_probability`` contrast U(contrast)
about the image mean and brightness U(brightness) of full scale, then back to uint8.
The expert labels the augmented state, so labels stay consistent (labels at load time).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from neural_rmp.config import Checker


@dataclass(frozen=True)
class AugmentParams:
    enabled: bool = True
    velocity_probability: float = 0.5
    velocity_scale: tuple[float, float] = (0.0, 2.0)
    velocity_rotation: tuple[float, float] = (0.0, 2 * np.pi)
    waypoint_probability: float = 0.5
    waypoint_rotation: tuple[float, float] = (0.0, 2 * np.pi)
    image_probability: float = 0.5
    contrast: tuple[float, float] = (0.5, 2.0)
    brightness: tuple[float, float] = (-0.2, 0.2)

    @classmethod
    def from_config(cls, node: Mapping[str, Any], origin: str) -> AugmentParams:
        check = Checker(node, "data.augment", origin)
        values: dict[str, Any] = {"enabled": bool(check.get("enabled"))}
        for key in ("velocity_probability", "waypoint_probability", "image_probability"):
            value = check.number(key, nonnegative=True)
            if value > 1:
                raise check.fail(key, f"must be a probability in [0, 1], got {value}")
            values[key] = value
        for key in ("velocity_scale", "velocity_rotation", "waypoint_rotation", "contrast",
                    "brightness"):
            low, high = check.vector(key, 2)
            if high < low:
                raise check.fail(key, f"must be [low, high] with low <= high, got {[low, high]}")
            values[key] = (low, high)
        return cls(**values)


def _rotate(xy: np.ndarray, angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.stack((c * xy[..., 0] - s * xy[..., 1], s * xy[..., 0] + c * xy[..., 1]), -1)


def augment_batch(batch: dict[str, np.ndarray], params: AugmentParams,
                  rngs: list[np.random.Generator]) -> dict[str, np.ndarray]:
    """Augmented copy of a batch (one generator per sample, so a sample's augmentation does not
    depend on the batch it is in)."""
    out = dict(batch)
    if not params.enabled:
        return out
    p = params
    draws = np.array([[g.random(), g.uniform(*p.velocity_scale), g.uniform(*p.velocity_rotation),
                       g.random(), g.uniform(*p.waypoint_rotation),
                       g.random(), g.uniform(*p.contrast), g.uniform(*p.brightness)]
                      for g in rngs]).reshape(len(rngs), 8)
    velocity_on = draws[:, 0] < p.velocity_probability
    if velocity_on.any():
        scaled = _rotate(batch["local_velocity"], draws[:, 2]) * draws[:, 1:2]
        out["local_velocity"] = np.where(velocity_on[:, None], scaled, batch["local_velocity"])
        out["speed"] = out["local_velocity"][:, 0].copy()
    waypoint_on = draws[:, 3] < p.waypoint_probability
    if waypoint_on.any():
        out["waypoint"] = np.where(waypoint_on[:, None], _rotate(batch["waypoint"], draws[:, 4]),
                                   batch["waypoint"])
    image_on = draws[:, 5] < p.image_probability
    if image_on.any():
        images = batch["images"].copy()
        for k in np.flatnonzero(image_on):
            images[k] = photometric(images[k], draws[k, 6], draws[k, 7])
        out["images"] = images
    return out


def photometric(image: np.ndarray, contrast: float, brightness: float) -> np.ndarray:
    """uint8 image with contrast about its mean and brightness (fraction of full scale)."""
    x = image.astype(np.float32) / 255.0
    mean = x.mean()
    y = (x - mean) * contrast + mean + brightness
    return np.clip(np.rint(y * 255.0), 0, 255).astype(np.uint8)
