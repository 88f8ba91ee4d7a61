"""RMP algebra: combine, pull back and resolve Riemannian Motion Policies.

An RMP on an n-dimensional task space is a pair (acceleration a, metric M). We carry RMPs in
*natural form* (force f = M a, metric M) because natural forms add: several RMPs on the same
space combine by summing their forces and metrics, then resolving a = M⁺ f. Every function is
vectorised over leading batch dimensions ("..."); nothing loops over cars or points in Python.

Pseudo-inverses are taken of symmetric matrices (metrics are symmetric by construction) with a
relative cut-off ``rcond`` on |eigenvalue| like ``numpy.linalg.pinv``; the matrix is first scaled
by its largest |eigenvalue| so that tiny but valid metrics (far obstacles weigh ~1e-190) neither
underflow nor overflow. A metric whose largest |eigenvalue| is below ``ABS_TINY`` counts as zero
and resolves to a zero acceleration. Hence all-zero metrics never give NaN or inf.
"""

from __future__ import annotations

import numpy as np

ABS_TINY = 1e-300
"""Largest |eigenvalue| below which a metric counts as exactly zero."""

DEFAULT_RCOND = 1e-15
"""numpy.linalg.pinv's cut-off, which the authors' solver used."""


def symmetric_part(m: np.ndarray) -> np.ndarray:
    """(M + Mᵀ) / 2 over the last two axes."""
    return 0.5 * (m + np.swapaxes(m, -1, -2))


def solve_sym2(m: np.ndarray, f: np.ndarray, rcond: float = DEFAULT_RCOND) -> np.ndarray:
    """x = M⁺ f for symmetric 2×2 metrics M (..., 2, 2) and vectors f (..., 2), closed form.

    Uses the eigen-decomposition M = λ₁P₁ + λ₂P₂ with spectral projectors P₁ + P₂ = I written
    stably as P₁,₂ = I/2 ± N/2, N = [[p, q], [q, −p]] / ρ, p = (m₁₁ − m₂₂)/2, q = m₁₂, ρ = √(p² + q²).
    """
    a = m[..., 0, 0]
    q = 0.5 * (m[..., 0, 1] + m[..., 1, 0])
    c = m[..., 1, 1]
    scale = np.abs(0.5 * (a + c)) + np.hypot(0.5 * (a - c), q)  # = max |eigenvalue|
    zero = scale < ABS_TINY
    inv_scale = 1.0 / np.where(zero, 1.0, scale)
    # Work with M / scale: eigenvalues in [-1, 1], the largest |eigenvalue| is 1.
    half_trace = 0.5 * (a + c) * inv_scale
    p = 0.5 * (a - c) * inv_scale
    q = q * inv_scale
    rho = np.hypot(p, q)
    lam1 = half_trace + rho
    lam2 = half_trace - rho
    keep1 = np.abs(lam1) > rcond
    keep2 = np.abs(lam2) > rcond
    inv1 = np.where(keep1, 1.0 / np.where(keep1, lam1, 1.0), 0.0)
    inv2 = np.where(keep2, 1.0 / np.where(keep2, lam2, 1.0), 0.0)
    distinct = rho > ABS_TINY
    inv_rho = np.where(distinct, 1.0 / np.where(distinct, rho, 1.0), 0.0)
    mean = 0.5 * (inv1 + inv2)
    diff = 0.5 * (inv1 - inv2) * inv_rho
    fx = f[..., 0] * inv_scale
    fy = f[..., 1] * inv_scale
    # M⁺ f = (mean·f + diff·[[p, q], [q, −p]] f) / scale.
    x0 = mean * fx + diff * (p * fx + q * fy)
    x1 = mean * fy + diff * (q * fx - p * fy)
    out = np.stack((x0, x1), axis=-1)
    return np.where(zero[..., None], 0.0, out)


def pinv_sym(m: np.ndarray, rcond: float = DEFAULT_RCOND) -> np.ndarray:
    """Pseudo-inverse of symmetric matrices (..., n, n) via ``numpy.linalg.eigh``.

    Same cut-off rule as :func:`solve_sym2`; used for task spaces other than 2-D.
    """
    lam, vec = np.linalg.eigh(symmetric_part(m))
    scale = np.max(np.abs(lam), axis=-1, keepdims=True)
    keep = (np.abs(lam) > rcond * scale) & (scale >= ABS_TINY)
    inv = np.where(keep, 1.0 / np.where(keep, lam, 1.0), 0.0)
    return np.einsum("...ij,...j,...kj->...ik", vec, inv, vec)


def solve_sym(m: np.ndarray, f: np.ndarray, rcond: float = DEFAULT_RCOND) -> np.ndarray:
    """x = M⁺ f for symmetric M (..., n, n) and f (..., n); closed form when n = 2."""
    if m.shape[-1] == 2:
        return solve_sym2(m, f, rcond)
    return np.einsum("...ij,...j->...i", pinv_sym(m, rcond), f)


def combine(
    forces: np.ndarray, metrics: np.ndarray, rcond: float = DEFAULT_RCOND
) -> tuple[np.ndarray, np.ndarray]:
    """Combine K RMPs given in natural form on one task space.

    forces (..., K, n) = Mₖaₖ, metrics (..., K, n, n) → (acceleration (..., n), metric (..., n, n))
    with metric A = Σ Mₖ and acceleration A⁺ Σ Mₖaₖ (the metric-weighted least-squares compromise).
    """
    metric = metrics.sum(axis=-3)
    return solve_sym(metric, forces.sum(axis=-2), rcond), metric


def pullback(
    accel: np.ndarray,
    metric: np.ndarray,
    jacobian: np.ndarray,
    bias: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Pull RMPs on P task spaces back to one configuration space and sum them.

    accel (..., P, n), metric (..., P, n, n), jacobian (..., P, n, m) with ẍ = J q̈ + bias,
    bias (..., P, n) the velocity-product terms (or None). Returns the natural form on the
    configuration space: force Σ Jᵀ A (ẍ − bias) (..., m) and metric Σ Jᵀ A J (..., m, m).
    """
    target = accel if bias is None else accel - bias
    jt = np.swapaxes(jacobian, -1, -2)
    jt_a = jt @ metric
    force = (jt_a @ target[..., None])[..., 0].sum(axis=-2)
    return force, (jt_a @ jacobian).sum(axis=-3)


def resolve(force: np.ndarray, metric: np.ndarray, rcond: float = DEFAULT_RCOND) -> np.ndarray:
    """Configuration-space acceleration q̈ = M⁺ f from a natural form (..., m), (..., m, m)."""
    return solve_sym(metric, force, rcond)
