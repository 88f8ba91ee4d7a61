"""A scan's end points read as samples of surfaces (``expert.obstacle_surface=scan``).

Neighbouring end points of a scan, in beam order, closer than ``jump`` m lie on one surface.
Each point stands for the surface half-way to its neighbours on it: its weight is that length
over ``length`` m, and its normal is perpendicular to the chord between those neighbours. A
point with no neighbour on its surface (a chair leg one beam hits) weighs 1 and has no normal:
it stays a point. The obstacle RMP (:func:`neural_rmp.rmp.leaves.obstacle_rmp`) then counts a
wall by how much of it is near rather than by how many beams hit it (the beams crowd where the
laser is close), and measures a control point's closing speed along the wall's normal, so that
driving along a wall closes on none of it. Robot frame, metres.
"""

from __future__ import annotations

import math

import numpy as np

from neural_rmp.compiled import njit


def scan_surfaces(obstacles: np.ndarray, mask: np.ndarray | None, jump: float,
                  length: float) -> tuple[np.ndarray, np.ndarray]:
    """Per end point of scans ``obstacles`` (..., M, 2) in beam order (``mask`` (..., M) of valid
    points, None: all): the weight (..., M) ≥ 0 (0 where masked) and the unit normal
    (..., M, 2) of the surface there (zero for a point with no neighbour on its surface; its sign
    is arbitrary). ``jump`` m: neighbours further apart are on different surfaces; ``length`` m:
    the surface a point of weight 1 stands for."""
    obstacles = np.asarray(obstacles, dtype=np.float64)
    batch, m = obstacles.shape[:-2], obstacles.shape[-2]
    cars = math.prod(batch)
    if mask is None:
        valid = np.ones((cars, m), bool)
    else:
        mask = np.asarray(mask)
        valid = np.ascontiguousarray(np.broadcast_to(
            mask if mask.dtype == np.bool_ else mask > 0, (*batch, m)).reshape(cars, m))
    weight = np.empty((cars, m))
    normal = np.empty((cars, m, 2))
    _surfaces(np.ascontiguousarray(obstacles.reshape(cars, m, 2)), valid, float(jump),
              float(length), weight, normal)
    return weight.reshape(*batch, m), normal.reshape(*batch, m, 2)


@njit(cache=True, nogil=True)
def _surfaces(obstacles, valid, jump, length, weight, normal):  # pragma: no cover - compiled
    m = obstacles.shape[1]
    for b in range(obstacles.shape[0]):
        for j in range(m):
            weight[b, j] = 0.0
            normal[b, j, 0] = 0.0
            normal[b, j, 1] = 0.0
            if not valid[b, j]:
                continue
            x, y = obstacles[b, j, 0], obstacles[b, j, 1]
            ahead_x, ahead_y, behind_x, behind_y = x, y, x, y
            spacing = 0.0
            sides = 0
            if j + 1 < m and valid[b, j + 1]:
                gap = math.hypot(obstacles[b, j + 1, 0] - x, obstacles[b, j + 1, 1] - y)
                if gap < jump:
                    ahead_x, ahead_y = obstacles[b, j + 1, 0], obstacles[b, j + 1, 1]
                    spacing += gap
                    sides += 1
            if j > 0 and valid[b, j - 1]:
                gap = math.hypot(x - obstacles[b, j - 1, 0], y - obstacles[b, j - 1, 1])
                if gap < jump:
                    behind_x, behind_y = obstacles[b, j - 1, 0], obstacles[b, j - 1, 1]
                    spacing += gap
                    sides += 1
            if sides == 0:  # a surface of its own: a point, as in the point model
                weight[b, j] = 1.0
                continue
            weight[b, j] = spacing / sides / length
            cx, cy = ahead_x - behind_x, ahead_y - behind_y
            chord = math.hypot(cx, cy)
            if chord > 0.0:
                normal[b, j, 0] = -cy / chord
                normal[b, j, 1] = cx / chord
