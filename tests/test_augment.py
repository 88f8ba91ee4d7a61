"""The paper's sample randomisation (neural_rmp.data.augment): photometric, counter-based draws."""

from __future__ import annotations

import numpy as np

from neural_rmp.data.augment import AugmentParams, augment_batch, photometric


def test_photometric_augmentation(rng):
    image = rng.integers(30, 200, (8, 8, 3), dtype=np.uint8)
    np.testing.assert_array_equal(photometric(image, 1.0, 0.0), image)
    brighter = photometric(image, 1.0, 0.1)
    assert abs(brighter.astype(float).mean() - image.mean() - 25.5) < 0.6
    flat = photometric(image, 0.5, 0.0).astype(float)
    assert flat.std() < 0.55 * image.std()
    batch = {"images": image[None], "local_velocity": np.array([[0.5, 0.0]]),
             "speed": np.array([0.5]), "waypoint": np.array([[1.0, 0.0]])}
    off = AugmentParams(velocity_probability=0, waypoint_probability=0, image_probability=0)
    same = augment_batch(batch, off, np.full((1, 8), 0.5))
    for key, value in batch.items():
        np.testing.assert_array_equal(same[key], value)


def test_sample_uniforms_are_uniform_and_independent_of_the_batch():
    from scipy import stats

    from neural_rmp.data.augment import sample_uniforms

    indices = np.arange(20000)
    u = sample_uniforms(7, 0, indices, 8)
    assert u.shape == (20000, 8) and u.min() >= 0 and u.max() < 1
    for k in range(8):  # each column uniform, columns uncorrelated
        assert stats.kstest(u[:, k], "uniform").pvalue > 1e-3
    assert np.abs(np.corrcoef(u.T) - np.eye(8)).max() < 0.05
    np.testing.assert_array_equal(sample_uniforms(7, 0, indices[[5, 3]], 8), u[[5, 3]])
    assert not np.allclose(sample_uniforms(7, 1, indices[:50], 8), u[:50])  # new epoch
    assert not np.allclose(sample_uniforms(8, 0, indices[:50], 8), u[:50])  # new seed


def test_batched_photometric_equals_per_image(rng):
    images = rng.integers(0, 256, (5, 8, 8, 3), dtype=np.uint8)
    contrast, brightness = rng.uniform(0.5, 2, 5), rng.uniform(-0.2, 0.2, 5)
    batched = photometric(images, contrast, brightness)
    for k in range(5):
        np.testing.assert_array_equal(batched[k], photometric(images[k], contrast[k],
                                                              brightness[k]))
