"""The three heads' output layouts and the RMP head's metric parametrisations.

- ``rmp``: per control point 2 accelerations + 3 metric numbers (m11, m12, m22), (B, P, 5);
  metric ``raw`` (the paper: the three numbers regressed directly, not guaranteed PSD),
  ``cholesky`` (M = L Lᵀ, L lower triangular with softplus diagonal: always PSD) or ``log``
  (the authors' released network: the target is the matrix log-form V diag(log(1 + λ)) Vᵀ of
  M = V diag(λ) Vᵀ, decoded as V diag(e^μ − 1) Vᵀ, which tames the metrics' exponential growth
  near obstacles).
- ``depth``: the scan (B, beams), m; with ``depth_sector=all`` the scan followed by the
  ranges of the labelling expert's rear beams (the full circle at the laser's spacing).
- ``controls``: [v̇ m/s², ψ̇ rad/s] (B, 2).

Each head is two branches (the released network's two 1280 → 640 → 640 MLPs); the branches'
outputs are concatenated, so the three heads cost the same up to their last layers.
"""

from __future__ import annotations

import torch
from torch.nn import functional as F

HEADS = ("rmp", "depth", "controls")
METRICS = ("raw", "cholesky", "log")
RMP_FORMS = ("full", "obstacle")  # what the rmp head predicts: every RMP | the obstacle RMPs
DEPTH_SECTORS = ("laser", "all")  # what the depth head predicts: the scan | the full circle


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


def symmetric_function(m: torch.Tensor, f, slope_at) -> torch.Tensor:
    """f applied to the eigenvalues of 2 × 2 symmetric matrices given as (..., 3) =
    (m11, m12, m22), returned in the same layout: f(M) = f(λ₋) I + s (M − λ₋ I) with
    s = (f(λ₊) − f(λ₋)) / (λ₊ − λ₋), and s = ``slope_at``(λ) = f′(λ) for (near-)equal
    eigenvalues. Closed form, so it exports to ONNX."""
    a, b, c = m[..., 0], m[..., 1], m[..., 2]
    centre = 0.5 * (a + c)
    radius = torch.sqrt(torch.clamp(0.25 * (a - c) ** 2 + b * b, min=1e-30))
    low, high = centre - radius, centre + radius
    close = radius < 1e-6 * (1.0 + centre.abs())
    f_low = f(low)
    chord = (f(high) - f_low) / torch.where(close, torch.ones_like(radius), 2.0 * radius)
    slope = torch.where(close, slope_at(centre), chord)
    return torch.stack((f_low + slope * (a - low), slope * b, f_low + slope * (c - low)), -1)


def log_metric(m: torch.Tensor) -> torch.Tensor:
    """(..., 3) metric → its log-form V diag(log(1 + λ)) Vᵀ (eigenvalues clamped above −1)."""
    return symmetric_function(m, lambda x: torch.log(torch.clamp(1.0 + x, min=1e-12)),
                              lambda x: 1.0 / torch.clamp(1.0 + x, min=1e-12))


def exp_metric(m: torch.Tensor) -> torch.Tensor:
    """Inverse of :func:`log_metric`: (..., 3) → V diag(e^μ − 1) Vᵀ."""
    return symmetric_function(m, lambda x: torch.exp(x) - 1.0, torch.exp)


def component_names(head: str) -> dict[str, slice]:
    """Loss components logged per head, as slices of the flattened label's last axis groups."""
    return {"rmp": {"accel": slice(0, 2), "metric": slice(2, 5)},
            "depth": {"depth": slice(None)},
            "controls": {"accel": slice(0, 1), "steering_rate": slice(1, 2)}}[head]
