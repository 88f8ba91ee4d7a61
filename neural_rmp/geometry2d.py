"""Analytic 2-D geometry: line-segment and disc worlds, ray casting and polygon contact.

World frame, metres. Used by the scripted scenarios and as ground truth in tests (the pybullet
laser must agree with it). Vectorised over rays, cars and shapes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


@dataclass(frozen=True)
class Shapes2D:
    """Obstacles: segments (S, 2, 2) as endpoint pairs and discs (C, 3) as (x, y, radius)."""

    segments: np.ndarray = field(default_factory=lambda: np.zeros((0, 2, 2)))
    discs: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))

    def __post_init__(self) -> None:
        segments = np.asarray(self.segments, dtype=float).reshape(-1, 2, 2)
        discs = np.asarray(self.discs, dtype=float).reshape(-1, 3)
        if (discs[:, 2] <= 0).any():
            raise ValueError("disc radii must be > 0")
        object.__setattr__(self, "segments", segments)
        object.__setattr__(self, "discs", discs)

    @staticmethod
    def box(x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
        """The four segments (4, 2, 2) of an axis-aligned rectangle."""
        c = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)
        return np.stack((c, np.roll(c, -1, axis=0)), axis=1)


def cast_rays(origins: np.ndarray, angles: np.ndarray, shapes: Shapes2D,
              max_range: float) -> np.ndarray:
    """Distance along each ray to the first hit, ``max_range`` when nothing is hit.

    origins (..., 2) world, angles (..., R) world ray directions in rad → ranges (..., R), m.
    """
    dirs = np.stack((np.cos(angles), np.sin(angles)), axis=-1)  # (..., R, 2)
    best = np.full(angles.shape, float(max_range))
    o = origins[..., None, None, :]  # (..., 1, 1, 2)
    d = dirs[..., :, None, :]  # (..., R, 1, 2)
    if shapes.segments.shape[0]:
        p = shapes.segments[:, 0]
        e = shapes.segments[:, 1] - p
        denom = _cross(d, e)  # (..., R, S)
        w = p - o
        crossing = np.abs(denom) > 1e-12  # parallel rays never hit (grazing is no hit)
        safe = np.where(crossing, denom, 1.0)
        t = _cross(w, e) / safe
        s = _cross(w, d) / safe
        hit = crossing & (t >= 0.0) & (s >= 0.0) & (s <= 1.0)
        best = np.minimum(best, np.where(hit, t, np.inf).min(axis=-1))
    if shapes.discs.shape[0]:
        c = shapes.discs[:, :2]
        r = shapes.discs[:, 2]
        oc = o - c  # (..., 1, C, 2)
        b = (d * oc).sum(-1)  # (..., R, C)
        cc = (oc * oc).sum(-1) - r * r
        disc = b * b - cc
        root = np.sqrt(np.maximum(disc, 0.0))
        t_near = -b - root
        t = np.where(t_near >= 0.0, t_near, -b + root)  # inside a disc: the exit point
        ok = (disc >= 0.0) & (t >= 0.0)
        best = np.minimum(best, np.where(ok, t, np.inf).min(axis=-1))
    return np.minimum(best, max_range)


def _segments_intersect(a0, a1, b0, b1) -> np.ndarray:
    """Whether segments a (..., A, 2) and b (B, 2) intersect, (..., A, B); touching counts."""
    a0 = a0[..., :, None, :]
    a1 = a1[..., :, None, :]
    da = a1 - a0
    db = b1 - b0
    d1 = _cross(da, b0 - a0)
    d2 = _cross(da, b1 - a0)
    d3 = _cross(db, a0 - b0)
    d4 = _cross(db, a1 - b0)
    return (d1 * d2 <= 0.0) & (d3 * d4 <= 0.0) & ~((d1 == 0) & (d2 == 0))


def _point_segment_distance(points: np.ndarray, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
    """Distance from points (..., N, 2) to segments (S, 2) endpoints → (..., N, S)."""
    e = p1 - p0
    ee = np.maximum((e * e).sum(-1), 1e-18)
    w = points[..., :, None, :] - p0
    t = np.clip((w * e).sum(-1) / ee, 0.0, 1.0)
    closest = p0 + t[..., None] * e
    diff = points[..., :, None, :] - closest
    return np.hypot(diff[..., 0], diff[..., 1])


def polygon_contacts(polygons: np.ndarray, shapes: Shapes2D, margin: float = 0.0) -> np.ndarray:
    """Whether each closed polygon (..., V, 2) touches an obstacle, within ``margin`` m.

    Contact: an obstacle segment crosses an edge, lies inside the polygon, comes within
    ``margin`` of the outline, or a disc comes within its radius + margin of the outline.
    """
    v0 = polygons
    v1 = np.roll(polygons, -1, axis=-2)
    hit = np.zeros(polygons.shape[:-2], dtype=bool)
    if shapes.segments.shape[0]:
        s0 = shapes.segments[:, 0]
        s1 = shapes.segments[:, 1]
        hit |= _segments_intersect(v0, v1, s0, s1).any(axis=(-1, -2))
        hit |= points_in_polygon(s0, polygons).any(axis=-1)
        if margin > 0.0:
            near = _point_segment_distance(v0, s0, s1).min(axis=(-1, -2)) <= margin
            ends = np.concatenate((s0, s1))
            e_near = _edge_distance(ends, v0, v1).min(axis=-1) <= margin
            hit |= near | e_near
    if shapes.discs.shape[0]:
        centres = shapes.discs[:, :2]
        dist = _edge_distance(centres, v0, v1)  # (..., C)
        inside = points_in_polygon(centres, polygons)
        hit |= ((dist <= shapes.discs[:, 2] + margin) | inside).any(axis=-1)
    return hit


def _edge_distance(points: np.ndarray, v0: np.ndarray, v1: np.ndarray) -> np.ndarray:
    """Distance from fixed points (N, 2) to the outline edges (..., V, 2) → (..., N)."""
    e = v1 - v0  # (..., V, 2)
    ee = np.maximum((e * e).sum(-1), 1e-18)
    w = points[:, None, :] - v0[..., None, :, :]  # (..., N, V, 2)
    t = np.clip((w * e[..., None, :, :]).sum(-1) / ee[..., None, :], 0.0, 1.0)
    diff = w - t[..., None] * e[..., None, :, :]
    return np.hypot(diff[..., 0], diff[..., 1]).min(axis=-1)


def points_in_polygon(points: np.ndarray, polygons: np.ndarray) -> np.ndarray:
    """Even-odd test of fixed points (N, 2) against polygons (..., V, 2) → (..., N) bool."""
    v0 = polygons[..., None, :, :]
    v1 = np.roll(polygons, -1, axis=-2)[..., None, :, :]
    px = points[:, None, 0]
    py = points[:, None, 1]
    straddle = (v0[..., 1] > py) != (v1[..., 1] > py)
    dy = np.where(straddle, v1[..., 1] - v0[..., 1], 1.0)
    x_cross = v0[..., 0] + (py - v0[..., 1]) * (v1[..., 0] - v0[..., 0]) / dy
    return (straddle & (px < x_cross)).sum(axis=-1) % 2 == 1


def fan_angles(fov_min: float, fov_step: float, first: int, count: int) -> np.ndarray:
    """Bearings of beams ``first … first + count − 1`` of a fan starting at ``fov_min`` and
    ``fov_step`` apart (both degrees), rad."""
    return np.deg2rad(fov_min + fov_step * (first + np.arange(count)))


def pairs(first: np.ndarray, second: np.ndarray | float) -> np.ndarray:
    """(..., 2): ``first`` (...) and ``second`` (broadcast to it) along a new last axis; what
    ``np.stack((first, second), -1)`` gives, at a third of its cost on small arrays."""
    first = np.asarray(first)
    out = np.empty((*first.shape, 2), dtype=np.result_type(first, second))
    out[..., 0] = first
    out[..., 1] = second
    return out


def beam_end_points(ranges: np.ndarray, cos: np.ndarray, sin: np.ndarray,
                    mount: np.ndarray) -> np.ndarray:
    """End points (..., beams, 2), robot frame, m, of beams with ranges (..., beams) m, whose
    angles have cosines ``cos`` and sines ``sin``, cast from the laser ``mount`` (x, y) m."""
    return pairs(mount[0] + ranges * cos, mount[1] + ranges * sin)
