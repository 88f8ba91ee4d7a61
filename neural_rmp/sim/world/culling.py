"""View culling: draw only the bodies a camera view can see (large maps render as fast as small).

pybullet's TinyRenderer draws every triangle of every body for every frame, and pays per body
even for one it skips, so a frame's cost grows with the map: a SLAM-style map is hundreds to
thousands of wall boxes (ragged edges, specks, unknown space), a procedural space a few dozen.
Culling hides, per view, the bodies the view cannot see; TinyRenderer skips a body whose colour
has zero alpha, so hiding is a colour change (:meth:`neural_rmp.sim.world.world.World.draw_only`
touches only the bodies that change).

Why it is exact for our cameras: each view is a pinhole with a horizontal optical axis and no
roll, so a pixel column looks along one bearing in the floor plane; walls are the tallest things
in a world, so a wall hides everything behind it (seen from below its top, the line of sight to
anything no taller passes through it); and geometry nearer than the near plane is clipped. Each
view casts rays in the floor plane across its horizontal field of view (``RAYS_PER_COLUMN`` a
pixel column plus every column's edge and centre, ``MARGIN_COLUMNS`` columns of margin each
side), each from the near plane out to the first wall face it enters (faces seen from inside a
box, and the last ``CORNER`` m of a face, do not stop it) or to the far plane, and marks every
``TILE``-sized grid cell it crosses. A body is drawn iff its bounding box touches a marked cell.
The tests hold the culled images equal to the full renders.

Modes (``rollout.view_culling``): ``on`` culls; ``merged`` also builds the world's boxes as
bodies of up to ``MERGE_SIZE`` neighbours (:func:`box_groups`), which cuts the per-body cost of
a very large map; its images equal the per-box ones to float rounding (about 1e-4 of the
pixels differ, by a few levels); ``auto`` culls worlds of at least ``CULL_MIN_BODIES`` bodies
and merges those of at least ``MERGE_MIN_BOXES`` boxes; ``off`` draws everything.

World frame, metres, radians.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numba
import numpy as np

RAYS_PER_COLUMN = 8
MARGIN_COLUMNS = 4
TILE = 1.0  # m, the grid cell of the visibility marks
CORNER = 0.002  # m at each end of a wall face that does not stop a ray


@numba.njit(cache=True, nogil=True)
def _marked_cells(ox, oy, angles, starts, far, faces, x0, y0, tile, nx, ny, cell_start,
                  cell_items, out):  # pragma: no cover - compiled
    """Mark in ``out`` (nx·ny) every cell each ray (from (ox, oy) along ``angles``) crosses
    until the first front-facing ``faces`` edge (x0, y0, x1, y1; outward normal on the right of
    x0→x1) hit at a distance ≥ ``starts`` (the near plane), or ``far``."""
    for k in range(angles.shape[0]):
        dx = math.cos(angles[k])
        dy = math.sin(angles[k])
        best = far
        fx = (ox - x0) / tile
        fy = (oy - y0) / tile
        cx = int(np.floor(fx))
        cy = int(np.floor(fy))
        sx = 1 if dx > 0 else -1
        sy = 1 if dy > 0 else -1
        tdx = tile / abs(dx) if dx != 0 else 1e30
        tdy = tile / abs(dy) if dy != 0 else 1e30
        tx = ((cx + (1 if dx > 0 else 0)) - fx) * tile / dx if dx != 0 else 1e30
        ty = ((cy + (1 if dy > 0 else 0)) - fy) * tile / dy if dy != 0 else 1e30
        entry = 0.0
        while entry <= best:
            if 0 <= cx < nx and 0 <= cy < ny:
                cell = cy * nx + cx
                out[cell] = True
                for j in range(cell_start[cell], cell_start[cell + 1]):
                    f = cell_items[j]
                    ex = faces[f, 2] - faces[f, 0]
                    ey = faces[f, 3] - faces[f, 1]
                    if dx * ey - dy * ex >= 0.0:  # d · n ≥ 0 with n = (ey, -ex): a back face
                        continue
                    denom = dx * ey - dy * ex
                    wx = faces[f, 0] - ox
                    wy = faces[f, 1] - oy
                    t = (wx * ey - wy * ex) / denom
                    s = (wx * dy - wy * dx) / denom
                    # within CORNER of a face's ends a ray passes (a gap between two boxes
                    # stays open to it whatever the rounding)
                    slack = CORNER / math.sqrt(ex * ex + ey * ey)
                    if t >= starts[k] and slack <= s <= 1.0 - slack and t < best:
                        best = t
            if tx < ty:
                entry = tx
                tx += tdx
                cx += sx
            else:
                entry = ty
                ty += tdy
                cy += sy


CULL_MIN_BODIES = 200  # view_culling=auto culls worlds of at least this many static bodies
MERGE_MIN_BOXES = 2000  # ... and merges the boxes of worlds of at least this many
MERGE_TILE = 2.0  # m: merged bodies hold boxes whose centres share a tile of this size
MERGE_SIZE = 16  # boxes at most per merged body (pybullet's limit of shapes in one array)
CULLING_MODES = ("auto", "on", "merged", "off")


def _check(mode: str) -> None:
    if mode not in CULLING_MODES:
        raise ValueError(f"view_culling must be one of {', '.join(CULLING_MODES)}, got {mode!r}")


def culls(mode: str, bodies: int) -> bool:
    """Whether ``view_culling`` ``mode`` culls a world of ``bodies`` static bodies."""
    _check(mode)
    return mode in ("on", "merged") or (mode == "auto" and bodies >= CULL_MIN_BODIES)


def merges(mode: str, boxes: int) -> bool:
    """Whether ``view_culling`` ``mode`` builds a world of ``boxes`` boxes as merged bodies."""
    _check(mode)
    return mode == "merged" or (mode == "auto" and boxes >= MERGE_MIN_BOXES)


def box_groups(boxes: Sequence, merge: bool) -> list[list[int]]:
    """The boxes (indices) each body of a world holds: one each, or with ``merge`` up to
    ``MERGE_SIZE`` of one kind whose centres share a ``MERGE_TILE`` tile, in box order."""
    if not merge:
        return [[k] for k in range(len(boxes))]
    tiles: dict[tuple, list[int]] = {}
    for k, box in enumerate(boxes):
        key = (math.floor(box.cx / MERGE_TILE), math.floor(box.cy / MERGE_TILE), box.kind)
        tiles.setdefault(key, []).append(k)
    return [members[i:i + MERGE_SIZE] for members in tiles.values()
            for i in range(0, len(members), MERGE_SIZE)]


def view_bearings(fov_horizontal: float, width: int) -> np.ndarray:
    """Sorted bearings (rad, counter-clockwise from the optical axis) of a view's culling rays:
    ``RAYS_PER_COLUMN`` a column evenly in angle, plus the exact bearings of every column's
    edge and centre (where the rasteriser samples), over the image and ``MARGIN_COLUMNS`` more
    columns each side."""
    tan_half = math.tan(math.radians(fov_horizontal) / 2)
    columns = np.arange(-MARGIN_COLUMNS, width + MARGIN_COLUMNS + 0.5, 0.5)
    samples = np.arctan((1.0 - 2.0 * columns / width) * tan_half)
    even = np.linspace(samples.min(), samples.max(),
                       RAYS_PER_COLUMN * (width + 2 * MARGIN_COLUMNS) + 1)
    return np.unique(np.concatenate((samples, even)))


class ViewCuller:
    """Which of a world's static bodies a camera view sees.

    ``bounds`` (N, 4): each body's bounding box (x0, y0, x1, y1); ``faces`` (F, 4): the
    occluding wall edges (x0, y0, x1, y1), counter-clockwise around each wall box; the views'
    horizontal field of view (deg), width (px) and near/far planes (m) from the camera."""

    def __init__(self, bounds: np.ndarray, faces: np.ndarray, fov_horizontal: float, width: int,
                 near: float, far: float, tile: float = TILE) -> None:
        bounds = np.asarray(bounds, dtype=float).reshape(-1, 4)
        faces = np.ascontiguousarray(np.asarray(faces, dtype=float).reshape(-1, 4))
        self.count = len(bounds)
        self.tile = float(tile)
        lo = np.concatenate([bounds[:, :2], faces[:, :2], faces[:, 2:], np.zeros((1, 2))])
        hi = np.concatenate([bounds[:, 2:], faces[:, :2], faces[:, 2:], np.zeros((1, 2))])
        self.x0, self.y0 = (float(v) for v in lo.min(axis=0) - tile)
        self.nx = int(np.ceil((hi[:, 0].max() + tile - self.x0) / tile)) + 1
        self.ny = int(np.ceil((hi[:, 1].max() + tile - self.y0) / tile)) + 1
        self.faces = faces
        self.cell_start, self.cell_items = self._bucket(
            np.minimum(faces[:, :2], faces[:, 2:]), np.maximum(faces[:, :2], faces[:, 2:]))
        self.body_start, self.body_cells = self._cells_of(bounds[:, :2], bounds[:, 2:])
        self.offsets = view_bearings(fov_horizontal, width)
        # a ray at bearing offset φ meets the near plane (depth ``near``) at near / cos φ, the
        # far plane at far / cos φ
        cos = np.maximum(np.cos(self.offsets), 1e-3)
        self.starts = near / cos
        self.far = float(far / cos.min())

    def _cells_of(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """CSR lists of the grid cells each box [lo, hi] touches."""
        top = [self.nx - 1, self.ny - 1]
        c0 = np.clip(np.floor((lo - [self.x0, self.y0]) / self.tile).astype(int), 0, top)
        c1 = np.clip(np.floor((hi - [self.x0, self.y0]) / self.tile).astype(int), 0, top)
        lists = [[cy * self.nx + cx for cy in range(a[1], b[1] + 1) for cx in range(a[0], b[0] + 1)]
                 for a, b in zip(c0, c1, strict=True)]
        start = np.zeros(len(lists) + 1, dtype=np.int64)
        start[1:] = np.cumsum([len(c) for c in lists])
        return start, np.array([i for c in lists for i in c], dtype=np.int64)

    def _bucket(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """CSR lists of the items whose box [lo, hi] touches each grid cell."""
        start, cells = self._cells_of(lo, hi)
        owner = np.repeat(np.arange(len(lo)), np.diff(start))
        order = np.argsort(cells, kind="stable")
        cell_start = np.zeros(self.nx * self.ny + 1, dtype=np.int64)
        cell_start[1:] = np.cumsum(np.bincount(cells, minlength=self.nx * self.ny))
        return cell_start, owner[order].astype(np.int64)

    def visible(self, eye: Sequence[float], heading: float) -> np.ndarray:
        """(N,) bool: the bodies a view from ``eye`` (x, y) looking along ``heading`` sees."""
        if not self.count:
            return np.zeros(0, dtype=bool)
        marked = np.zeros(self.nx * self.ny, dtype=bool)
        _marked_cells(float(eye[0]), float(eye[1]), heading + self.offsets, self.starts,
                      self.far, self.faces, self.x0, self.y0, self.tile, self.nx, self.ny,
                      self.cell_start, self.cell_items, marked)
        return np.logical_or.reduceat(marked[self.body_cells], self.body_start[:-1])
