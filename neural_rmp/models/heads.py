"""The three heads' output layouts and the RMP head's metric parametrisations.

- ``rmp``: per control point 2 accelerations + 3 metric numbers (m11, m12, m22), (B, P, 5);
  metric ``raw`` (the paper: the three numbers regressed directly, not guaranteed PSD) or
  ``cholesky`` (M = L Lᵀ, L lower triangular with softplus diagonal: always PSD).
- ``depth``: the scan (B, beams), m.
- ``controls``: [v̇ m/s², ψ̇ rad/s] (B, 2).

Each head is two branches (the released network's two 1280 → 640 → 640 MLPs); the branches'
outputs are concatenated, so the three heads cost the same up to their last layers.
"""

from __future__ import annotations

import torch
from torch.nn import functional as F

HEADS = ("rmp", "depth", "controls")
METRICS = ("raw", "cholesky")


def head_sizes(head: str, points: int, beams: int) -> tuple[int, int]:
    """Output sizes of the two branches."""
    if head == "rmp":
        return 2 * points, 3 * points
    if head == "depth":
        return beams - beams // 2, beams // 2
    if head == "controls":
        return 1, 1
    raise ValueError(f"head must be one of {', '.join(HEADS)}; got {head!r}")


def label_shape(head: str, points: int, beams: int) -> tuple[int, ...]:
    return {"rmp": (points, 5), "depth": (beams,), "controls": (2,)}[head]


def cholesky_metric(raw: torch.Tensor) -> torch.Tensor:
    """(..., 3) unconstrained → (..., 3) = (m11, m12, m22) of L Lᵀ, L = [[s(a), 0], [b, s(c)]]."""
    l11 = F.softplus(raw[..., 0])
    l21 = raw[..., 1]
    l22 = F.softplus(raw[..., 2])
    return torch.stack((l11 * l11, l11 * l21, l21 * l21 + l22 * l22), -1)


def component_names(head: str) -> dict[str, slice]:
    """Loss components logged per head, as slices of the flattened label's last axis groups."""
    return {"rmp": {"accel": slice(0, 2), "metric": slice(2, 5)},
            "depth": {"depth": slice(None)},
            "controls": {"accel": slice(0, 1), "steering_rate": slice(1, 2)}}[head]
