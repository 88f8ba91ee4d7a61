"""The rmp head's metric forms: the closed-form 2 × 2 matrix functions against eigh, the
log-form round trip, the network's target transform, and an ONNX export of a log-form net."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from neural_rmp.models.metric_forms import (
    cholesky_metric,
    exp_metric,
    log_metric,
    symmetric_function,
)
from neural_rmp.models.network import NavigationNet


def random_symmetric(rng, n: int) -> np.ndarray:
    """(n, 3) upper triangles, with diagonal and repeated-eigenvalue cases mixed in."""
    m = rng.normal(0, 2, (n, 3))
    m[: n // 4, 1] = 0.0                      # diagonal
    m[n // 4: n // 2, 2] = m[n // 4: n // 2, 0]
    m[n // 4: n // 2, 1] = 0.0                # multiples of the identity
    m[n // 2: n // 2 + 5, 1] = 1e-9           # nearly repeated
    m[n // 2: n // 2 + 5, 2] = m[n // 2: n // 2 + 5, 0]
    return m


def full(m: np.ndarray) -> np.ndarray:
    return np.stack((np.stack((m[:, 0], m[:, 1]), -1), np.stack((m[:, 1], m[:, 2]), -1)), -2)


@pytest.mark.parametrize("name", ["exp", "sin", "cube"])
def test_symmetric_function_matches_eigh(name):
    f = {"exp": np.exp, "sin": np.sin, "cube": lambda x: x ** 3}[name]
    t = {"exp": (torch.exp, torch.exp), "sin": (torch.sin, torch.cos),
         "cube": (lambda x: x ** 3, lambda x: 3 * x ** 2)}[name]
    m = random_symmetric(np.random.default_rng(0), 200)
    w, v = np.linalg.eigh(full(m))
    want = np.einsum("nij,nj,nkj->nik", v, f(w), v)
    got = symmetric_function(torch.from_numpy(m), *t).numpy()
    np.testing.assert_allclose(full(got), want, rtol=1e-7, atol=1e-7 * np.abs(want).max())


def test_log_form_round_trips_and_is_the_matrix_log1p():
    rng = np.random.default_rng(1)
    a = rng.normal(0, 1, (300, 2, 2))
    psd = np.einsum("nij,nkj->nik", a, a) * np.exp(rng.uniform(-4, 6, (300, 1, 1)))
    m = np.stack((psd[:, 0, 0], psd[:, 0, 1], psd[:, 1, 1]), -1)
    encoded = log_metric(torch.from_numpy(m))
    w, v = np.linalg.eigh(psd)
    want = np.einsum("nij,nj,nkj->nik", v, np.log1p(w), v)
    np.testing.assert_allclose(full(encoded.numpy()), want, rtol=1e-9, atol=1e-9)
    back = exp_metric(encoded).numpy()
    np.testing.assert_allclose(back, m, rtol=1e-8, atol=1e-8 * np.abs(m).max())
    # the heavy tail is tamed: metric numbers spanning 5 decades become a few units
    assert np.abs(m).max() / np.abs(m).min() > 1e4 and np.abs(encoded.numpy()).max() < 12


def test_log_net_regresses_log_form_targets_and_decodes_to_label_units():
    torch.manual_seed(0)
    net = NavigationNet(head="rmp", points=12, metric="log", widths=(8, 16, 32, 64, 128),
                        image_features=32, encoder=16, hidden=32)
    rng = np.random.default_rng(2)
    a = rng.normal(0, 1, (64, 12, 2, 2))
    psd = np.einsum("npij,npkj->npik", a, a) * np.exp(rng.uniform(-3, 5, (64, 12, 1, 1)))
    labels = torch.from_numpy(np.concatenate(
        (rng.normal(0, 1, (64, 12, 2)), psd[..., 0, 0, None], psd[..., 0, 1, None],
         psd[..., 1, 1, None]), -1))
    inputs = {k: torch.randn(64, d) for k, d in (("waypoint", 2), ("local_velocity", 2),
                                                  ("yaw_rate", 1))}
    net.set_statistics(inputs, labels.float())
    targets = net.normalise(labels)
    # statistics are those of the log-form targets: normalised targets have mean 0, std 1
    assert torch.allclose(targets.mean(0), torch.zeros(12, 5, dtype=targets.dtype), atol=1e-5)
    assert torch.allclose(targets.std(0), torch.ones(12, 5, dtype=targets.dtype), atol=1e-4)
    np.testing.assert_allclose(net.physical(targets).numpy(), labels.numpy(), rtol=1e-5,
                               atol=1e-6 * float(labels.abs().max()))
    raw = NavigationNet(head="rmp", points=12, metric="raw", widths=(8, 16, 32, 64, 128),
                        image_features=32, encoder=16, hidden=32)
    raw.set_statistics(inputs, labels.float())
    assert float(raw.label_std[:, 2:].max()) > 20 * float(net.label_std[:, 2:].max())


def test_log_net_exports_to_onnx_with_the_decode_inside(tmp_path):
    import onnxruntime

    from neural_rmp.deploy.onnx_export import ExportedNetwork, example_inputs

    torch.manual_seed(0)
    net = NavigationNet(head="rmp", points=12, metric="log", widths=(8, 16, 32, 64, 128),
                        image_features=32, encoder=16, hidden=32).eval()
    net.label_std.fill_(0.5)
    wrapped = ExportedNetwork(net).eval()
    args = example_inputs(net, (64, 64), batch=3)
    args = (torch.randint(0, 255, args[0].shape, dtype=torch.uint8),
            *(torch.randn(a.shape) for a in args[1:]))
    path = tmp_path / "log.onnx"
    torch.onnx.export(wrapped, args, path, input_names=list(wrapped.input_names),
                      output_names=["prediction"], opset_version=17, dynamo=False)
    session = onnxruntime.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    got = session.run(None, {n: a.numpy() for n, a in zip(wrapped.input_names, args,
                                                          strict=True)})[0]
    with torch.no_grad():
        want = wrapped(*args).numpy()
    np.testing.assert_allclose(got, want, rtol=1e-4, atol=1e-5)
    assert np.abs(want[..., 2:]).max() > 0


def test_cholesky_metric_is_positive_semi_definite():
    m = cholesky_metric(torch.randn(500, 3) * 3).numpy()
    assert np.all(np.linalg.eigvalsh(full(m)) >= -1e-6)
