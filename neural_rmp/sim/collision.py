"""Footprint collision: the car's outline through its control points against the world.

Stricter than the authors' ray test (which let the body sink 4–8 cm into a wall): a car
collides when its outline polygon touches or contains an obstacle edge or disc, or comes within
``margin`` m of one. A car whose origin lies on an occupied cell of the floorplan (inside a
solid obstacle, where no edge is crossed) collides too. Cars far from everything are cleared by
a cheap distance test first.
"""

from __future__ import annotations

import numpy as np

from neural_rmp.geometry2d import Shapes2D, polygon_contacts
from neural_rmp.rmp.ackermann import CarState
from neural_rmp.sim.floorplan import FREE, OCCUPIED, Floorplan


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
