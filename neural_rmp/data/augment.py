"""The paper's randomisation of training samples (docs/reference.md, "Data, labels, networks and
training"), per sample and seeded.

Velocity: with probability ``velocity_probability`` the local velocity (vx, vy) is scaled by
U(velocity_scale) and rotated by U(velocity_rotation) rad (the speed input follows its new x).
Waypoint: with probability ``waypoint_probability`` rotated about the robot by
U(waypoint_rotation) rad. Image: with probability ``image_probability`` contrast U(contrast)
about the image mean and brightness U(brightness) of full scale, then back to uint8.
The expert labels the augmented state, so labels stay consistent (labels at load time).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from neural_rmp.config import Checker
from neural_rmp.sim.planning.recovery import turn_round_states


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


_GOLDEN = np.uint64(0x9E3779B97F4A7C15)


def _mix64(z: np.ndarray) -> np.ndarray:
    """splitmix64's finaliser: a bijective 64-bit hash (uint64 arrays, wrapping arithmetic)."""
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


def sample_uniforms(seed: int, epoch: int, indices: np.ndarray, count: int) -> np.ndarray:
    """(N, count) uniforms in [0, 1), a pure function of (seed, epoch, index, k): a sample's
    augmentation does not depend on the batch or worker that reads it (counter-based, so a
    whole batch is drawn in a few vectorised operations)."""
    with np.errstate(over="ignore"):
        key = _mix64(_mix64(np.uint64(seed & (2**64 - 1)) + _GOLDEN)
                     + np.uint64(epoch & (2**64 - 1)) * _GOLDEN)
        z = (np.asarray(indices, dtype=np.int64).astype(np.uint64)[:, None] * np.uint64(count)
             + np.arange(count, dtype=np.uint64)[None]) * _GOLDEN + key
        z = _mix64(_mix64(z))
    return (z >> np.uint64(11)).astype(np.float64) * 2.0**-53


def augment_batch(batch: dict[str, np.ndarray], params: AugmentParams,
                  uniforms: np.ndarray) -> dict[str, np.ndarray]:
    """Augmented copy of a batch; ``uniforms`` (N, 8) in [0, 1) per sample (see
    :func:`sample_uniforms`): [velocity on, scale, rotation, waypoint on, rotation, image on,
    contrast, brightness]."""
    out = dict(batch)
    if not params.enabled:
        return out
    p = params
    u = np.asarray(uniforms, dtype=np.float64).reshape(-1, 8)

    def between(k: int, bounds: tuple[float, float]) -> np.ndarray:
        return bounds[0] + (bounds[1] - bounds[0]) * u[:, k]

    velocity_on = u[:, 0] < p.velocity_probability
    if velocity_on.any():
        scaled = (_rotate(batch["local_velocity"], between(2, p.velocity_rotation))
                  * between(1, p.velocity_scale)[:, None])
        out["local_velocity"] = np.where(velocity_on[:, None], scaled, batch["local_velocity"])
        out["speed"] = out["local_velocity"][:, 0].copy()
    waypoint_on = u[:, 3] < p.waypoint_probability
    if waypoint_on.any():
        rotated = _rotate(batch["waypoint"], between(4, p.waypoint_rotation))
        out["waypoint"] = np.where(waypoint_on[:, None], rotated, batch["waypoint"])
    image_on = np.flatnonzero(u[:, 5] < p.image_probability)
    if image_on.size:
        images = batch["images"].copy()
        images[image_on] = photometric(images[image_on], between(6, p.contrast)[image_on],
                                       between(7, p.brightness)[image_on])
        out["images"] = images
    return out


def hold_turn_rounds(raw: dict[str, np.ndarray], augmented: dict[str, np.ndarray],
                     angle: float, slower_than: float) -> dict[str, np.ndarray]:
    """``augmented`` with the waypoint and velocity of ``raw`` put back in the frames a planned
    manoeuvre drove (their label is the plan's command for the stored waypoint and odometry)
    and in those the augmentation turned into a turn-round state (whose label no expert
    decision on the frame gives); the images stay augmented."""
    held = turn_round_states(augmented["waypoint"], augmented["speed"], angle, slower_than)
    if "planned" in raw:
        held |= np.asarray(raw["planned"], dtype=bool)
    if not held.any():
        return augmented
    out = dict(augmented)
    for name in ("waypoint", "local_velocity", "speed"):
        out[name] = np.where(held.reshape(-1, *[1] * (raw[name].ndim - 1)), raw[name],
                             augmented[name])
    return out


def photometric(images: np.ndarray, contrast, brightness) -> np.ndarray:
    """uint8 image(s) (..., H, W, C) with contrast about each image's mean and brightness
    (fraction of full scale); ``contrast`` and ``brightness`` are scalars or one per image.
    Computed in float32 on the 0-255 scale, in place on one buffer."""
    lead = images.shape[:-3]
    flat = images.reshape(int(np.prod(lead, dtype=np.int64)), -1)
    c = np.broadcast_to(np.asarray(contrast, np.float32), lead).reshape(-1, 1)
    b = np.broadcast_to(np.asarray(brightness, np.float32), lead).reshape(-1, 1)
    mean = flat.mean(axis=1, dtype=np.float32, keepdims=True)
    y = flat.astype(np.float32)
    y -= mean
    y *= c
    y += mean + np.float32(255.0) * b
    np.rint(y, out=y)
    np.clip(y, 0, 255, out=y)
    return y.astype(np.uint8).reshape(images.shape)


def turn_round_rule(cfg) -> tuple[float, float] | None:
    """(angle rad, speed m/s) of the turn-round states ``data.turn_round`` plans manoeuvres
    in (``rollout.turn_round_angle``, ``turn_round_speed``); None when it is off."""
    if str(cfg.data.get("turn_round", "none")) == "none":
        return None
    return math.radians(float(cfg.rollout.turn_round_angle)), float(cfg.rollout.turn_round_speed)
