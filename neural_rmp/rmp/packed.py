"""The per-point RMP as five numbers, the layout of the rmp head's labels and predictions:
(ẍ, ÿ) m/s² and the metric's upper triangle (m11, m12, m22), robot frame."""

from __future__ import annotations

import numpy as np

RMP_FIELDS = ("accel_x", "accel_y", "m11", "m12", "m22")


def pack_rmp(accel: np.ndarray, metric: np.ndarray) -> np.ndarray:
    """(..., P, 2) accelerations and (..., P, 2, 2) metrics → (..., P, 5)."""
    return np.concatenate((accel, metric[..., 0, 0:1], metric[..., 0, 1:2], metric[..., 1, 1:2]),
                          axis=-1)


def unpack_rmp(packed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(..., P, 5) → accelerations (..., P, 2) and symmetric metrics (..., P, 2, 2)."""
    accel = packed[..., 0:2]
    m11, m12, m22 = packed[..., 2], packed[..., 3], packed[..., 4]
    metric = np.stack((np.stack((m11, m12), -1), np.stack((m12, m22), -1)), -2)
    return accel, metric
