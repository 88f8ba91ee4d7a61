"""Geometry of an indoor space: walls, furniture and clutter as boxes and cylinders.

World frame, metres, radians. A :class:`Layout` is what the pybullet world is built from and
what the occupancy grid is rasterised from, so the laser, the camera, the planner and the
collision test all see the same geometry.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from neural_rmp.sim.maps.floorplan import FREE, OCCUPIED, UNKNOWN, Floorplan

WALL_HEIGHT = 2.5  # m


@dataclass(frozen=True)
class Box:
    """A box of full size (sx, sy, height) centred at (cx, cy) on the floor, rotated by yaw."""

    cx: float
    cy: float
    sx: float
    sy: float
    yaw: float = 0.0
    height: float = WALL_HEIGHT
    kind: str = "wall"  # wall | furniture | clutter

    def corners(self) -> np.ndarray:
        """(4, 2) corners, counter-clockwise."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        half = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * [self.sx / 2, self.sy / 2]
        return np.stack((self.cx + c * half[:, 0] - s * half[:, 1],
                         self.cy + s * half[:, 0] + c * half[:, 1]), axis=-1)


@dataclass(frozen=True)
class Cylinder:
    """An upright cylinder of ``radius`` and ``height`` standing at (cx, cy)."""

    cx: float
    cy: float
    radius: float
    height: float = 0.8
    kind: str = "clutter"


@dataclass(frozen=True)
class Door:
    """A door gap of ``width`` m centred at (x, y) in a wall running along ``axis`` (x or y)."""

    x: float
    y: float
    width: float
    axis: str


@dataclass
class Layout:
    """Everything in a space. ``bounds`` = (x_min, y_min, x_max, y_max) of the outer walls."""

    bounds: tuple[float, float, float, float]
    boxes: list[Box] = field(default_factory=list)
    cylinders: list[Cylinder] = field(default_factory=list)
    rooms: list[tuple[float, float, float, float]] = field(default_factory=list)
    doors: list[Door] = field(default_factory=list)
    outside: list[tuple[float, float, float, float]] = field(default_factory=list)

    def rasterise(self, resolution: float = 0.05, margin: float = 0.5,
                  name: str = "space") -> Floorplan:
        """Occupancy grid: a cell is occupied when its centre lies in a box or a cylinder;
        cells outside the outer walls (and cut-out corners) are unknown."""
        x0, y0, x1, y1 = self.bounds
        ox, oy = x0 - margin, y0 - margin
        width = int(np.ceil((x1 - x0 + 2 * margin) / resolution))
        height = int(np.ceil((y1 - y0 + 2 * margin) / resolution))
        grid = np.full((height, width), FREE, dtype=np.int8)
        shift = 4  # sub-pixel bits for OpenCV's fixed-point coordinates
        scale = (1 << shift) / resolution

        def to_px(xy: np.ndarray) -> np.ndarray:
            return np.round((xy - [ox, oy]) * scale - (1 << shift) / 2).astype(np.int32)

        outside = np.zeros((height, width), dtype=np.uint8)
        rects = [(ox, oy, x0, oy + height * resolution), (x1, oy, ox + width * resolution,
                 oy + height * resolution), (ox, oy, ox + width * resolution, y0),
                 (ox, y1, ox + width * resolution, oy + height * resolution), *self.outside]
        for rx0, ry0, rx1, ry1 in rects:
            poly = np.array([[rx0, ry0], [rx1, ry0], [rx1, ry1], [rx0, ry1]])
            cv2.fillPoly(outside, [to_px(poly)], 1, lineType=cv2.LINE_8, shift=shift)
        occupied = np.zeros((height, width), dtype=np.uint8)
        for box in self.boxes:
            cv2.fillPoly(occupied, [to_px(box.corners())], 1, lineType=cv2.LINE_8, shift=shift)
        for cyl in self.cylinders:
            centre = to_px(np.array([cyl.cx, cyl.cy]))
            cv2.circle(occupied, tuple(int(v) for v in centre), round(cyl.radius * scale),
                       1, thickness=-1, lineType=cv2.LINE_8, shift=shift)
        grid[outside > 0] = UNKNOWN
        grid[occupied > 0] = OCCUPIED
        return Floorplan(grid, resolution, (ox, oy, 0.0), name=name)
