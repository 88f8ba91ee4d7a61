"""2-D ray casting against segments and discs as one compiled loop (the fast laser).

For geometry that stands taller than the laser plane (every wall, piece of furniture and clutter
item in our spaces) this equals pybullet's ray test against the extruded world; the tests hold
the two together. World frame, metres.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from neural_rmp.geometry2d import Shapes2D


@numba.njit(cache=True, nogil=True)
def _cast(ox, oy, angles, segments, discs, max_range, out):  # pragma: no cover - compiled
    for i in range(ox.shape[0]):
        for j in range(angles.shape[1]):
            dx = math.cos(angles[i, j])
            dy = math.sin(angles[i, j])
            best = max_range
            for k in range(segments.shape[0]):
                px = segments[k, 0, 0]
                py = segments[k, 0, 1]
                ex = segments[k, 1, 0] - px
                ey = segments[k, 1, 1] - py
                denom = dx * ey - dy * ex
                if abs(denom) <= 1e-12:
                    continue
                wx = px - ox[i]
                wy = py - oy[i]
                t = (wx * ey - wy * ex) / denom
                if t < 0.0 or t >= best:
                    continue
                s = (wx * dy - wy * dx) / denom
                if 0.0 <= s <= 1.0:
                    best = t
            for k in range(discs.shape[0]):
                cx = ox[i] - discs[k, 0]
                cy = oy[i] - discs[k, 1]
                b = dx * cx + dy * cy
                cc = cx * cx + cy * cy - discs[k, 2] * discs[k, 2]
                disc = b * b - cc
                if disc < 0.0:
                    continue
                root = math.sqrt(disc)
                t = -b - root
                if t < 0.0:
                    t = -b + root
                if 0.0 <= t < best:
                    best = t
            out[i, j] = best


def cast_rays_fast(origins: np.ndarray, angles: np.ndarray, shapes: Shapes2D,
                   max_range: float) -> np.ndarray:
    """Same contract as :func:`neural_rmp.geometry2d.cast_rays` for origins (B, 2) and
    angles (B, R): ranges (B, R), m."""
    origins = np.ascontiguousarray(origins, dtype=np.float64).reshape(-1, 2)
    angles = np.ascontiguousarray(np.broadcast_to(angles, (origins.shape[0], angles.shape[-1])),
                                  dtype=np.float64)
    out = np.empty(angles.shape)
    _cast(origins[:, 0].copy(), origins[:, 1].copy(), angles,
          np.ascontiguousarray(shapes.segments), np.ascontiguousarray(shapes.discs),
          float(max_range), out)
    return out
