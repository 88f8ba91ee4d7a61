"""Footprint collision: the car's outline through its control points against the world.

Stricter than the authors' ray test (which let the body sink 4–8 cm into a wall): a car
collides when its outline polygon touches or contains an obstacle edge or disc, or comes within
``margin`` m of one. A car whose origin lies on an occupied cell of the floorplan (inside a
solid obstacle, where no edge is crossed) collides too. Cars far from everything are cleared by
a cheap distance test first. Without a margin (the default) and on an unrotated floorplan the
whole test is one compiled loop per car (the same arithmetic as the array form, which serves
the other cases and checks it in the tests).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from neural_rmp.geometry2d import Shapes2D, polygon_contacts
from neural_rmp.rmp.ackermann import CarState
from neural_rmp.sim.maps.floorplan import FREE, OCCUPIED, Floorplan


class FootprintChecker:
    """Collision test for a batch of cars of one vehicle in one world."""

    def __init__(self, shapes: Shapes2D, outline: np.ndarray, margin: float = 0.0,
                 floorplan: Floorplan | None = None) -> None:
        if margin < 0:
            raise ValueError(f"collision margin must be >= 0 m, got {margin}")
        self.shapes = shapes
        self.floorplan = floorplan
        self.outline = np.asarray(outline, dtype=float)
        self.margin = float(margin)
        self.reach = float(np.max(np.hypot(*self.outline.T))) + self.margin + 1e-6
        seg = shapes.segments
        self._p0 = seg[:, 0]
        self._edge = seg[:, 1] - seg[:, 0]
        self._edge_len2 = np.maximum((self._edge**2).sum(-1), 1e-18)
        self._clearance = None
        if floorplan is not None:
            import cv2

            free = (floorplan.grid == FREE).astype(np.uint8)
            self._clearance = (cv2.distanceTransform(free, cv2.DIST_L2, 5).astype(np.float64)
                               * floorplan.resolution)

    def _near(self, centres: np.ndarray) -> np.ndarray:
        """(B,) whether anything may lie within the car's reach of its origin.

        With a floorplan, a car whose cell keeps more than reach + 1.5 cells of clearance is
        certainly clear (a cell centre is at most half a cell diagonal from the car's origin,
        and obstacles at most half a cell diagonal beyond the cells they occupy); the rest get
        the exact distance test to every edge and disc.
        """
        near = np.ones(len(centres), dtype=bool)
        if self._clearance is not None:
            cells = self.floorplan.world_to_cell(centres)
            inside = self.floorplan.inside(cells)
            rows, cols = np.where(inside, cells[:, 0], 0), np.where(inside, cells[:, 1], 0)
            slack = 1.5 * self.floorplan.resolution
            near = ~inside | (self._clearance[rows, cols] <= self.reach + slack)
            if not near.any():
                return near
            exact = np.zeros(len(centres), dtype=bool)
            exact[near] = self._near_exact(centres[near])
            return exact
        return self._near_exact(centres)

    def _near_exact(self, centres: np.ndarray) -> np.ndarray:
        near = np.zeros(len(centres), dtype=bool)
        if len(self._p0):
            w = centres[:, None, :] - self._p0
            t = np.clip((w * self._edge).sum(-1) / self._edge_len2, 0.0, 1.0)
            d = np.hypot(*(w - t[..., None] * self._edge).transpose(2, 0, 1))
            near |= d.min(axis=1) <= self.reach
        if len(self.shapes.discs):
            c = self.shapes.discs
            d = np.hypot(centres[:, None, 0] - c[:, 0], centres[:, None, 1] - c[:, 1]) - c[:, 2]
            near |= d.min(axis=1) <= self.reach
        return near

    def collides(self, state: CarState) -> np.ndarray:
        """(B,) bool for B cars."""
        if self.margin == 0.0 and self._clearance is not None and \
                self.floorplan.origin[2] == 0.0 and np.ndim(state.x):
            return self._collides_compiled(state)
        return self.collides_arrays(state)

    def _collides_compiled(self, state: CarState) -> np.ndarray:
        plan = self.floorplan
        hit = np.zeros(len(state.x), dtype=bool)
        _footprint_hits(np.asarray(state.x, dtype=float), np.asarray(state.y, dtype=float),
                        np.cos(state.theta), np.sin(state.theta), self.outline, self.reach,
                        1.5 * plan.resolution, self._clearance, plan.grid == OCCUPIED,
                        float(plan.origin[0]), float(plan.origin[1]), float(plan.resolution),
                        self.shapes.segments.reshape(-1, 4), self.shapes.discs.reshape(-1, 3),
                        hit)
        return hit

    def collides_arrays(self, state: CarState) -> np.ndarray:
        """:meth:`collides` as numpy arrays (any margin, any floorplan)."""
        centres = np.atleast_2d(np.stack((np.atleast_1d(state.x), np.atleast_1d(state.y)), -1))
        hit = np.zeros(len(centres), dtype=bool)
        near = np.flatnonzero(self._near(centres))
        if near.size:
            cars = state.select(near) if np.ndim(state.x) else state
            polygons = cars.to_world_frame(np.broadcast_to(self.outline,
                                                           (near.size, *self.outline.shape)))
            hit[near] = polygon_contacts(polygons, self.shapes, self.margin)
        if self.floorplan is not None:
            cells = self.floorplan.world_to_cell(centres)
            inside = self.floorplan.inside(cells)
            rows, cols = np.where(inside, cells[:, 0], 0), np.where(inside, cells[:, 1], 0)
            hit |= inside & (self.floorplan.grid[rows, cols] == OCCUPIED)
        return hit


@numba.njit(cache=True, nogil=True)
def _footprint_hits(xs, ys, cos, sin, outline, reach, slack, clearance, occupied, ox, oy, res,
                    segments, discs, hit):  # pragma: no cover - compiled
    """:meth:`FootprintChecker.collides_arrays` with margin 0, per car, into hit (B,)."""
    h, w = clearance.shape
    nv = outline.shape[0]
    for b in range(xs.shape[0]):
        x, y = xs[b], ys[b]
        row = math.floor((y - oy) / res)
        col = math.floor((x - ox) / res)
        inside = 0 <= row < h and 0 <= col < w
        if inside and occupied[row, col]:
            hit[b] = True
            continue
        if inside and clearance[row, col] > reach + slack:
            continue  # certainly clear
        near_d = math.inf
        for k in range(segments.shape[0]):
            ex = segments[k, 2] - segments[k, 0]
            ey = segments[k, 3] - segments[k, 1]
            wx = x - segments[k, 0]
            wy = y - segments[k, 1]
            t = min(max((wx * ex + wy * ey) / max(ex * ex + ey * ey, 1e-18), 0.0), 1.0)
            near_d = min(near_d, math.hypot(wx - t * ex, wy - t * ey))
        for k in range(discs.shape[0]):
            near_d = min(near_d, math.hypot(x - discs[k, 0], y - discs[k, 1]) - discs[k, 2])
        if not near_d <= reach:
            continue
        c, s = cos[b], sin[b]
        vx = np.empty(nv)
        vy = np.empty(nv)
        for i in range(nv):
            vx[i] = x + c * outline[i, 0] - s * outline[i, 1]
            vy[i] = y + s * outline[i, 0] + c * outline[i, 1]
        hit[b] = _polygon_touches(vx, vy, segments, discs)


@numba.njit(cache=True, nogil=True)
def _polygon_touches(vx, vy, segments, discs):  # pragma: no cover - compiled
    """geometry2d.polygon_contacts (margin 0) for one closed polygon (vx, vy)."""
    nv = vx.shape[0]
    for k in range(segments.shape[0]):
        b0x, b0y, b1x, b1y = segments[k, 0], segments[k, 1], segments[k, 2], segments[k, 3]
        dbx, dby = b1x - b0x, b1y - b0y
        crossings = 0
        for i in range(nv):
            j = (i + 1) % nv
            dax, day = vx[j] - vx[i], vy[j] - vy[i]
            d1 = dax * (b0y - vy[i]) - day * (b0x - vx[i])
            d2 = dax * (b1y - vy[i]) - day * (b1x - vx[i])
            d3 = dbx * (vy[i] - b0y) - dby * (vx[i] - b0x)
            d4 = dbx * (vy[j] - b0y) - dby * (vx[j] - b0x)
            if d1 * d2 <= 0.0 and d3 * d4 <= 0.0 and not (d1 == 0 and d2 == 0):
                return True
            if (vy[i] > b0y) != (vy[j] > b0y):  # even-odd test of the segment's start
                x_cross = vx[i] + (b0y - vy[i]) * (vx[j] - vx[i]) / (vy[j] - vy[i])
                if b0x < x_cross:
                    crossings += 1
        if crossings % 2 == 1:
            return True
    for k in range(discs.shape[0]):
        px, py, r = discs[k, 0], discs[k, 1], discs[k, 2]
        best = math.inf
        crossings = 0
        for i in range(nv):
            j = (i + 1) % nv
            ex, ey = vx[j] - vx[i], vy[j] - vy[i]
            wx, wy = px - vx[i], py - vy[i]
            t = min(max((wx * ex + wy * ey) / max(ex * ex + ey * ey, 1e-18), 0.0), 1.0)
            best = min(best, math.hypot(wx - t * ex, wy - t * ey))
            if (vy[i] > py) != (vy[j] > py):
                x_cross = vx[i] + (py - vy[i]) * (vx[j] - vx[i]) / (vy[j] - vy[i])
                if px < x_cross:
                    crossings += 1
        if best <= r or crossings % 2 == 1:
            return True
    return False
