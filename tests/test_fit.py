"""The fit report: R² against its textbook property, and a report on smoke checkpoints."""

from __future__ import annotations

import numpy as np
import pytest

from neural_rmp.eval.fit import fit_report, main, r_squared


def test_r_squared_of_a_least_squares_line_is_the_squared_correlation():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(500, 3))
    y = 2.0 * x + rng.normal(scale=[0.5, 1.0, 3.0], size=(500, 3))
    fitted = np.empty_like(y)
    for k in range(3):
        slope, intercept = np.polyfit(x[:, k], y[:, k], 1)
        fitted[:, k] = slope * x[:, k] + intercept
    want = [np.corrcoef(x[:, k], y[:, k])[0, 1] ** 2 for k in range(3)]
    np.testing.assert_allclose(r_squared(y, fitted), want, rtol=1e-10)
    np.testing.assert_allclose(r_squared(y, y), 1.0)
    np.testing.assert_allclose(r_squared(y, np.broadcast_to(y.mean(0), y.shape)), 0.0,
                               atol=1e-12)
    assert np.isnan(r_squared(np.ones((5, 1)), np.zeros((5, 1))))[0]


@pytest.mark.parametrize("head, names", [("rmp", {"accel_x", "accel_y", "m11", "m12", "m22"}),
                                         ("controls", {"accel", "steering_rate"}),
                                         ("depth", {"depth"})])
def test_fit_report_on_smoke_checkpoints(checkpoints, head, names, tmp_path):
    report = fit_report(checkpoints[head], frames=200)
    assert report["head"] == head and set(report["r2"]) == names
    assert 0 < report["frames"] <= 200
    assert all(v <= 1.0 for v in report["r2"].values())
    assert main([str(checkpoints[head]), "--frames", "50", "--json",
                 str(tmp_path / "fit.json")]) == 0
    assert main([str(tmp_path / "missing.ckpt")]) == 2
