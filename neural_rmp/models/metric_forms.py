"""The metric parametrisations of a per-point RMP head (torch; the head itself is in
:mod:`neural_rmp.heads`): ``raw`` (the paper: the three numbers m11, m12, m22 regressed
directly, not guaranteed PSD), ``cholesky`` (M = L Lᵀ, L lower triangular with softplus
diagonal: always PSD) or ``log`` (the authors' released network: the target is the matrix
log-form V diag(log(1 + λ)) Vᵀ of M = V diag(λ) Vᵀ, decoded as V diag(e^μ − 1) Vᵀ, which tames
the metrics' exponential growth near obstacles).
"""

from __future__ import annotations

import torch
from torch.nn import functional as F

METRICS = ("raw", "cholesky", "log")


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
