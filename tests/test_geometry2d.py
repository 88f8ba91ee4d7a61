"""Analytic ray casting and footprint contact against hand-computed cases."""

from __future__ import annotations

import numpy as np
import pytest

from neural_rmp.geometry2d import (
    Shapes2D,
    cast_rays,
    pairs,
    points_in_polygon,
    polygon_contacts,
)

ROOM = Shapes2D(Shapes2D.box(-2.0, -1.0, 3.0, 1.0))


def test_rays_in_a_box_hit_the_walls_at_analytic_distances():
    origin = np.array([0.5, 0.25])
    angles = np.array([0.0, np.pi / 2, np.pi, -np.pi / 2, np.arctan2(0.75, 2.5)])
    ranges = cast_rays(origin, angles, ROOM, 50.0)
    np.testing.assert_allclose(ranges, [2.5, 0.75, 2.5, 1.25, np.hypot(2.5, 0.75)])


def test_rays_against_a_disc_and_max_range():
    shapes = Shapes2D(discs=np.array([[2.0, 0.0, 0.5]]))
    ranges = cast_rays(np.zeros(2), np.array([0.0, np.pi, np.arcsin(0.5 / 2.0)]), shapes, 10.0)
    np.testing.assert_allclose(ranges, [1.5, 10.0, np.sqrt(4.0 - 0.25)], atol=1e-6)
    # From inside a disc the ray stops at its boundary.
    inside = cast_rays(np.array([2.0, 0.0]), np.array([0.0]), shapes, 10.0)
    np.testing.assert_allclose(inside, [0.5])


def test_parallel_rays_do_not_hit_and_batch_shapes():
    wall = Shapes2D(np.array([[[0.0, 1.0], [5.0, 1.0]]]))
    assert cast_rays(np.zeros(2), np.array([0.0]), wall, 7.0)[0] == 7.0
    origins = np.zeros((3, 4, 2))
    angles = np.broadcast_to(np.array([np.pi / 2]), (3, 4, 1))
    ranges = cast_rays(origins, angles, wall, 7.0)
    assert ranges.shape == (3, 4, 1)
    np.testing.assert_allclose(ranges, 1.0)


SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


@pytest.mark.parametrize("segment,touches", [
    ([[0.5, -1.0], [0.5, 2.0]], True),     # crosses
    ([[0.2, 0.2], [0.4, 0.4]], True),      # inside
    ([[1.0, -1.0], [1.0, 2.0]], True),     # touches an edge
    ([[1.05, -1.0], [1.05, 2.0]], False),  # 5 cm outside
    ([[2.0, 2.0], [3.0, 3.0]], False),
])
def test_polygon_contacts_segments(segment, touches):
    shapes = Shapes2D(np.array([segment]))
    assert bool(polygon_contacts(SQUARE, shapes)) is touches


def test_polygon_contacts_margin_and_discs():
    near = Shapes2D(np.array([[[1.05, -1.0], [1.05, 2.0]]]))
    assert not polygon_contacts(SQUARE, near, margin=0.04)
    assert polygon_contacts(SQUARE, near, margin=0.06)
    corner = Shapes2D(np.array([[[1.03, 1.03], [3.0, 3.0]]]))  # only the end is near
    assert polygon_contacts(SQUARE, corner, margin=0.05)
    discs = Shapes2D(discs=np.array([[1.3, 0.5, 0.25]]))
    assert not polygon_contacts(SQUARE, discs)
    assert polygon_contacts(SQUARE, discs, margin=0.06)
    assert polygon_contacts(SQUARE, Shapes2D(discs=np.array([[0.5, 0.5, 0.1]])))  # inside
    batch = np.stack([SQUARE, SQUARE + 5.0])
    np.testing.assert_array_equal(polygon_contacts(batch, Shapes2D(np.array(
        [[[0.5, -1.0], [0.5, 2.0]]]))), [True, False])


def test_points_in_polygon():
    pts = np.array([[0.5, 0.5], [1.5, 0.5], [-0.1, 0.9]])
    np.testing.assert_array_equal(points_in_polygon(pts, SQUARE), [True, False, False])


def test_bad_discs_rejected():
    with pytest.raises(ValueError, match="radii"):
        Shapes2D(discs=np.array([[0.0, 0.0, -1.0]]))


def test_pairs_is_the_stack_of_two_arrays_along_a_new_last_axis():
    rng = np.random.default_rng(0)
    for shape in [(), (3,), (2, 5)]:
        a, b = rng.normal(size=shape), rng.normal(size=shape)
        assert np.array_equal(pairs(a, b), np.stack((a, b), -1))
        assert np.array_equal(pairs(a, 0.0), np.stack((a, np.zeros_like(a)), -1))
    assert pairs(np.arange(3), 0.5).dtype == np.float64
