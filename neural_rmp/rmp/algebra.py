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

    M is scaled to M̂ = M / max|λ| so that |λ̂_max| = 1. If |λ̂_min| = |det M̂| > rcond, M̂ is
    inverted through its adjugate; otherwise M̂ is rank one to within rcond and M̂⁺ = M̂ / λ̂²_max
    = M̂. Then M⁺ f = M̂⁺ (f / max|λ|).
    """
    a = m[..., 0, 0]
    c = m[..., 1, 1]
    q = 0.5 * (m[..., 0, 1] + m[..., 1, 0])
    p = 0.5 * (a - c)
    scale = np.abs(0.5 * (a + c)) + np.sqrt(p * p + q * q)  # = max |eigenvalue|
    nonzero = scale >= ABS_TINY
    inv_scale = nonzero / np.where(nonzero, scale, 1.0)  # 0 for a zero metric
    an = a * inv_scale
    cn = c * inv_scale
    qn = q * inv_scale
    fx = f[..., 0] * inv_scale
    fy = f[..., 1] * inv_scale
    det = an * cn - qn * qn
    full = np.abs(det) > rcond
    inv_det = 1.0 / np.where(full, det, 1.0)
    out = np.empty(np.broadcast_shapes(m.shape[:-1], f.shape))
    out[..., 0] = np.where(full, cn * fx - qn * fy, an * fx + qn * fy) * inv_det
    out[..., 1] = np.where(full, an * fy - qn * fx, qn * fx + cn * fy) * inv_det
    return out


def pinv_sym(m: np.ndarray, rcond: float = DEFAULT_RCOND) -> np.ndarray:
    """Pseudo-inverse of symmetric matrices (..., n, n) via ``numpy.linalg.eigh``.

    Same cut-off rule as :func:`solve_sym2`; used for task spaces other than 2-D.
    """
    lam, vec = np.linalg.eigh(symmetric_part(m))
    scale = np.max(np.abs(lam), axis=-1, keepdims=True)
    keep = (np.abs(lam) > rcond * scale) & (scale >= ABS_TINY)
    inv = np.where(keep, 1.0 / np.where(keep, lam, 1.0), 0.0)
    return np.einsum("...ij,...j,...kj->...ik", vec, inv, vec)


def project_psd(m: np.ndarray, floor: float = 0.0) -> np.ndarray:
    """Nearest (Frobenius) symmetric matrices (..., n, n) with eigenvalues ≥ ``floor``: the
    symmetric part with its eigenvalues clipped. A network's predicted metric need not be
    positive semi-definite; an indefinite one can turn a solve's direction around."""
    lam, vec = np.linalg.eigh(symmetric_part(m))
    return np.einsum("...ij,...j,...kj->...ik", vec, np.maximum(lam, floor), vec)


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
    if metric.shape[-2:] == (2, 2) and jacobian.shape[-2:] == (2, 2):
        return _pullback_2x2(target, metric, jacobian)
    jt = np.swapaxes(jacobian, -1, -2)
    jt_a = jt @ metric
    force = (jt_a @ target[..., None])[..., 0].sum(axis=-2)
    return force, (jt_a @ jacobian).sum(axis=-3)


def _pullback_2x2(
    target: np.ndarray, metric: np.ndarray, jacobian: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`pullback` written out for 2-D task and configuration spaces (the car's case)."""
    a, b, c = metric[..., 0, 0], 0.5 * (metric[..., 0, 1] + metric[..., 1, 0]), metric[..., 1, 1]
    j00, j01, j10, j11 = (jacobian[..., 0, 0], jacobian[..., 0, 1], jacobian[..., 1, 0],
                          jacobian[..., 1, 1])
    # A J, column by column.
    aj00 = a * j00 + b * j10
    aj10 = b * j00 + c * j10
    aj01 = a * j01 + b * j11
    aj11 = b * j01 + c * j11
    tx, ty = target[..., 0], target[..., 1]
    batch = aj00.shape[:-1]
    force = np.empty((*batch, 2))
    force[..., 0] = (aj00 * tx + aj10 * ty).sum(axis=-1)
    force[..., 1] = (aj01 * tx + aj11 * ty).sum(axis=-1)
    config_metric = np.empty((*batch, 2, 2))
    config_metric[..., 0, 0] = (j00 * aj00 + j10 * aj10).sum(axis=-1)
    config_metric[..., 0, 1] = config_metric[..., 1, 0] = (j00 * aj01 + j10 * aj11).sum(axis=-1)
    config_metric[..., 1, 1] = (j01 * aj01 + j11 * aj11).sum(axis=-1)
    return force, config_metric


def resolve(force: np.ndarray, metric: np.ndarray, rcond: float = DEFAULT_RCOND) -> np.ndarray:
    """Configuration-space acceleration q̈ = M⁺ f from a natural form (..., m), (..., m, m)."""
    return solve_sym(metric, force, rcond)
