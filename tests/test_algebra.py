"""RMP algebra against numpy's pseudo-inverse and brute-force least squares."""

from __future__ import annotations

import numpy as np
import pytest

from neural_rmp.rmp import algebra


def random_psd(rng: np.random.Generator, n: int, rank: int,
               batch: tuple[int, ...] = ()) -> np.ndarray:
    factors = rng.normal(size=(*batch, n, rank)) * rng.uniform(0.01, 10.0, size=(*batch, 1, 1))
    return factors @ np.swapaxes(factors, -1, -2)


@pytest.mark.parametrize("rank", [0, 1, 2])
def test_solve_sym2_matches_numpy_pinv(rng, rank):
    m = random_psd(rng, 2, rank, (500,)) if rank else np.zeros((500, 2, 2))
    f = rng.normal(size=(500, 2))
    expected = np.einsum("bij,bj->bi", np.linalg.pinv(m, hermitian=True), f)
    got = algebra.solve_sym2(m, f)
    scale = 1.0 + np.abs(expected).max(axis=-1, keepdims=True)
    np.testing.assert_allclose(got / scale, expected / scale, atol=1e-9)


def test_solve_sym2_indefinite_and_tiny(rng):
    sym = rng.normal(size=(300, 2, 2))
    sym = sym + np.swapaxes(sym, -1, -2)
    f = rng.normal(size=(300, 2))
    np.testing.assert_allclose(algebra.solve_sym2(sym, f),
                               np.einsum("bij,bj->bi", np.linalg.pinv(sym), f), rtol=1e-7,
                               atol=1e-8)
    # Tiny but valid metrics (far obstacles) are scale-invariant, never inf or NaN.
    tiny = random_psd(rng, 2, 2, (50,)) * 1e-250
    fi = np.einsum("bij,bj->bi", tiny, f[:50])
    np.testing.assert_allclose(algebra.solve_sym2(tiny, fi), f[:50], rtol=1e-6, atol=1e-8)
    denormal = np.full((2, 2), 1e-320)
    assert np.all(algebra.solve_sym2(denormal, np.ones(2)) == 0.0)


def test_pinv_sym_general_dimension(rng):
    m = random_psd(rng, 3, 2, (100,))
    np.testing.assert_allclose(algebra.pinv_sym(m), np.linalg.pinv(m, hermitian=True),
                               atol=1e-8 * np.abs(np.linalg.pinv(m)).max())


def _brute_force_least_squares(accel, metric, jac):
    """argmin_q Σ‖J_i q − a_i‖²_{A_i} by stacking √A_i J_i and √A_i a_i (minimum norm)."""
    rows, rhs = [], []
    for a_i, m_i, j_i in zip(accel, metric, jac, strict=True):
        lam, vec = np.linalg.eigh(m_i)
        root = vec @ np.diag(np.sqrt(np.clip(lam, 0.0, None))) @ vec.T
        rows.append(root @ j_i)
        rhs.append(root @ a_i)
    return np.linalg.lstsq(np.concatenate(rows), np.concatenate(rhs), rcond=None)[0]


@pytest.mark.parametrize("rank", [1, 2])
def test_pullback_resolve_equals_brute_force(rng, rank):
    for _ in range(50):
        points = 12
        metric = random_psd(rng, 2, rank, (points,))
        metric[rng.uniform(size=points) < 0.25] = 0.0  # points with no RMP
        accel = rng.normal(size=(points, 2))
        jac = rng.normal(size=(points, 2, 2))
        force, config_metric = algebra.pullback(accel, metric, jac)
        q = algebra.resolve(force, config_metric)
        expected = _brute_force_least_squares(accel, metric, jac)
        np.testing.assert_allclose(q, expected, rtol=1e-6, atol=1e-9)


def test_pullback_bias_is_subtracted(rng):
    metric = random_psd(rng, 2, 2, (4,))
    accel = rng.normal(size=(4, 2))
    bias = rng.normal(size=(4, 2))
    jac = rng.normal(size=(4, 2, 2))
    with_bias = algebra.resolve(*algebra.pullback(accel, metric, jac, bias))
    shifted = algebra.resolve(*algebra.pullback(accel - bias, metric, jac))
    np.testing.assert_allclose(with_bias, shifted)


def test_combine_is_metric_weighted_compromise(rng):
    # Equal metrics average the accelerations; a zero metric has no say.
    a = rng.normal(size=(3, 2))
    metrics = np.stack([np.eye(2), np.eye(2), np.zeros((2, 2))])
    accel, metric = algebra.combine(a * np.array([1, 1, 0])[:, None], metrics)
    np.testing.assert_allclose(accel, a[:2].mean(axis=0))
    np.testing.assert_allclose(metric, 2 * np.eye(2))
    # Orthogonal rank-1 metrics decide one axis each.
    ex, ey = np.diag([1.0, 0.0]), np.diag([0.0, 3.0])
    accel, _ = algebra.combine(np.array([[2.0, 0.0], [0.0, 3.0 * -1.5]]), np.stack([ex, ey]))
    np.testing.assert_allclose(accel, [2.0, -1.5])
    # Batched combine equals one-by-one.
    m = random_psd(rng, 2, 2, (7, 5))
    aa = rng.normal(size=(7, 5, 2))
    f = np.einsum("bkij,bkj->bki", m, aa)
    batched, _ = algebra.combine(f, m)
    singles = np.stack([algebra.combine(f[i], m[i])[0] for i in range(7)])
    np.testing.assert_allclose(batched, singles)


def test_pullback_general_dimensions_equal_brute_force(rng):
    # 3-D task spaces onto a 2-D configuration space take the generic (matmul) path.
    metric = random_psd(rng, 3, 2, (6,))
    accel = rng.normal(size=(6, 3))
    jac = rng.normal(size=(6, 3, 2))
    q = algebra.resolve(*algebra.pullback(accel, metric, jac))
    np.testing.assert_allclose(q, _brute_force_least_squares(accel, metric, jac), rtol=1e-6)
    # 2-D task onto 3-D configuration (rank-deficient): minimum-norm solution.
    metric2 = random_psd(rng, 2, 2, (1,))
    jac2 = rng.normal(size=(1, 2, 3))
    accel2 = rng.normal(size=(1, 2))
    q2 = algebra.resolve(*algebra.pullback(accel2, metric2, jac2))
    np.testing.assert_allclose(q2, _brute_force_least_squares(accel2, metric2, jac2), rtol=1e-6,
                               atol=1e-9)


def test_project_psd_is_the_nearest_psd_matrix(rng):
    m = rng.normal(size=(200, 2, 2)) * 3.0
    projected = algebra.project_psd(m)
    np.testing.assert_allclose(projected, np.swapaxes(projected, -1, -2), atol=1e-12)
    assert np.linalg.eigvalsh(projected).min() > -1e-12
    psd = random_psd(rng, 2, 2, (50,))
    np.testing.assert_allclose(algebra.project_psd(psd), psd, rtol=1e-10, atol=1e-12)
    # brute force: no PSD matrix on a grid around it is closer in the Frobenius norm
    sym = 0.5 * (m + np.swapaxes(m, -1, -2))
    best = np.linalg.norm(projected - sym, axis=(1, 2))
    for a in np.linspace(0, 6, 13):
        for c in np.linspace(0, 6, 13):
            for b in np.linspace(-6, 6, 25):
                if a * c - b * b < 0:
                    continue
                candidate = np.array([[a, b], [b, c]])
                assert (np.linalg.norm(candidate - sym, axis=(1, 2)) >= best - 1e-9).all()
