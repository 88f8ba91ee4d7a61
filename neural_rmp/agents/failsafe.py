"""The safe command for when a network's output or the car's inputs cannot be trusted: brake
toward rest and hold the steering. Shared by the learned agents in closed loop and the car's
runtime controller, so that simulation measures the behaviour the car has."""

from __future__ import annotations

import numpy as np

BRAKE_DECEL = 4.0  # m/s², the default braking deceleration of the safe command


def brake_controls(speed: np.ndarray, dt: float, decel: float = BRAKE_DECEL) -> np.ndarray:
    """[v̇ m/s², ψ̇ rad/s] (B, 2) that slow each car toward rest at ``decel`` m/s² without passing
    through zero within one step of ``dt`` s, steering rate 0 (the steering is held).
    ``speed`` (B,) is the signed speed in m/s (x forward); a non-finite speed gets v̇ = 0."""
    speed = np.atleast_1d(np.asarray(speed, dtype=float))
    finite = np.isfinite(speed)
    magnitude = np.minimum(np.abs(np.where(finite, speed, 0.0)) / float(dt), float(decel))
    accel = -np.sign(np.where(finite, speed, 0.0)) * magnitude
    return np.stack((accel, np.zeros_like(accel)), -1)


def untrusted_rows(*arrays: np.ndarray) -> np.ndarray:
    """(B,) bool: cars whose row holds a NaN or infinite value in any of ``arrays``, each
    (B, ...)."""
    bad = None
    for a in arrays:
        a = np.asarray(a, dtype=float)
        rows = ~np.isfinite(a.reshape(a.shape[0], -1)).all(axis=1)
        bad = rows if bad is None else bad | rows
    return bad
