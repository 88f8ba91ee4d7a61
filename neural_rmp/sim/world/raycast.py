"""2-D ray casting against segments and discs, compiled (the fast laser).

:func:`cast_rays_fast` tests every ray against every shape; :class:`GridRayCaster` walks a
uniform grid and tests only the shapes in the cells a ray crosses (what the laser uses; the
tests hold the two equal).

For geometry that stands taller than the laser plane (every wall, piece of furniture and clutter
item in our spaces) this equals pybullet's ray test against the extruded world; the tests hold
the two together. World frame, metres.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from neural_rmp.geometry2d import Shapes2D
from neural_rmp.threads import pick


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


@numba.njit(cache=True, nogil=True)
def _hit_segment(ox, oy, dx, dy, seg, best):  # pragma: no cover - compiled
    px = seg[0, 0]
    py = seg[0, 1]
    ex = seg[1, 0] - px
    ey = seg[1, 1] - py
    denom = dx * ey - dy * ex
    if abs(denom) <= 1e-12:
        return best
    wx = px - ox
    wy = py - oy
    t = (wx * ey - wy * ex) / denom
    if t < 0.0 or t >= best:
        return best
    s = (wx * dy - wy * dx) / denom
    if 0.0 <= s <= 1.0:
        return t
    return best


@numba.njit(cache=True, nogil=True)
def _hit_disc(ox, oy, dx, dy, disc, best):  # pragma: no cover - compiled
    cx = ox - disc[0]
    cy = oy - disc[1]
    b = dx * cx + dy * cy
    cc = cx * cx + cy * cy - disc[2] * disc[2]
    d = b * b - cc
    if d < 0.0:
        return best
    root = math.sqrt(d)
    t = -b - root
    if t < 0.0:
        t = -b + root
    if 0.0 <= t < best:
        return t
    return best


@numba.njit(cache=True, nogil=True)
def _cast_origin(ox, oy, angles, segments, discs, x0, y0, cell, nx, ny, seg_start, seg_items,
                 disc_start, disc_items, max_range, out, i):  # pragma: no cover - compiled
    """Amanatides–Woo traversal of a uniform grid; each cell lists the shapes whose bounding
    box overlaps it; a ray stops once its best hit lies before the current cell's exit. The
    rays (R,) of origin i into out[i]."""
    for j in range(angles.shape[1]):
        dx = math.cos(angles[i, j])
        dy = math.sin(angles[i, j])
        best = max_range
        gx = (ox[i] - x0) / cell
        gy = (oy[i] - y0) / cell
        cx = math.floor(gx)
        cy = math.floor(gy)
        if cx < 0 or cx >= nx or cy < 0 or cy >= ny:  # outside the grid: test everything
            for k in range(segments.shape[0]):
                best = _hit_segment(ox[i], oy[i], dx, dy, segments[k], best)
            for k in range(discs.shape[0]):
                best = _hit_disc(ox[i], oy[i], dx, dy, discs[k], best)
            out[i, j] = best
            continue
        step_x = 1 if dx > 0 else -1
        step_y = 1 if dy > 0 else -1
        inf = 1e300
        t_dx = abs(cell / dx) if dx != 0.0 else inf
        t_dy = abs(cell / dy) if dy != 0.0 else inf
        if dx > 0:
            t_x = (math.floor(gx) + 1.0 - gx) * cell / dx
        elif dx < 0:
            t_x = (gx - math.floor(gx)) * cell / -dx
        else:
            t_x = inf
        if dy > 0:
            t_y = (math.floor(gy) + 1.0 - gy) * cell / dy
        elif dy < 0:
            t_y = (gy - math.floor(gy)) * cell / -dy
        else:
            t_y = inf
        while True:
            c = cy * nx + cx
            for k in range(seg_start[c], seg_start[c + 1]):
                best = _hit_segment(ox[i], oy[i], dx, dy, segments[seg_items[k]], best)
            for k in range(disc_start[c], disc_start[c + 1]):
                best = _hit_disc(ox[i], oy[i], dx, dy, discs[disc_items[k]], best)
            t_exit = min(t_x, t_y)
            if best <= t_exit or t_exit >= max_range:
                break
            if t_x < t_y:
                cx += step_x
                t_x += t_dx
            else:
                cy += step_y
                t_y += t_dy
            if cx < 0 or cx >= nx or cy < 0 or cy >= ny:
                break
        out[i, j] = best


@numba.njit(cache=True, nogil=True)
def _cast_serial(ox, oy, angles, segments, discs, x0, y0, cell, nx, ny, seg_start, seg_items,
                 disc_start, disc_items, max_range, out):  # pragma: no cover - compiled
    for i in range(ox.shape[0]):
        _cast_origin(ox, oy, angles, segments, discs, x0, y0, cell, nx, ny, seg_start,
                     seg_items, disc_start, disc_items, max_range, out, i)


@numba.njit(cache=True, nogil=True, parallel=True)
def _cast_parallel(ox, oy, angles, segments, discs, x0, y0, cell, nx, ny, seg_start,
                   seg_items, disc_start, disc_items, max_range, out):  # pragma: no cover
    for i in numba.prange(ox.shape[0]):
        _cast_origin(ox, oy, angles, segments, discs, x0, y0, cell, nx, ny, seg_start,
                     seg_items, disc_start, disc_items, max_range, out, i)


class GridRayCaster:
    """Ray casting against fixed shapes with a uniform grid of ``cell`` m (the fast laser)."""

    def __init__(self, shapes: Shapes2D, cell: float = 0.5) -> None:
        self.shapes = shapes
        self.segments = np.ascontiguousarray(shapes.segments, dtype=np.float64)
        self.discs = np.ascontiguousarray(shapes.discs, dtype=np.float64)
        lo_hi = [self.segments.reshape(-1, 2)]
        if len(self.discs):
            r = self.discs[:, 2:3]
            lo_hi += [self.discs[:, :2] - r, self.discs[:, :2] + r]
        pts = np.concatenate(lo_hi) if any(len(a) for a in lo_hi) else np.zeros((1, 2))
        self.cell = float(cell)
        self.x0, self.y0 = pts.min(axis=0) - cell
        x1, y1 = pts.max(axis=0) + cell
        self.nx = int(np.ceil((x1 - self.x0) / cell))
        self.ny = int(np.ceil((y1 - self.y0) / cell))
        seg_lo = np.minimum(self.segments[:, 0], self.segments[:, 1]) if len(self.segments) \
            else np.zeros((0, 2))
        seg_hi = np.maximum(self.segments[:, 0], self.segments[:, 1]) if len(self.segments) \
            else np.zeros((0, 2))
        self.seg_start, self.seg_items = self._bucket(seg_lo, seg_hi)
        disc_lo = self.discs[:, :2] - self.discs[:, 2:3]
        disc_hi = self.discs[:, :2] + self.discs[:, 2:3]
        self.disc_start, self.disc_items = self._bucket(disc_lo, disc_hi)

    def _bucket(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """CSR lists of the items whose box [lo, hi] overlaps each cell (1 cm of slack)."""
        cells: list[list[int]] = [[] for _ in range(self.nx * self.ny)]
        for k in range(len(lo)):
            c0 = np.floor((lo[k] - [self.x0, self.y0] - 0.01) / self.cell).astype(int)
            c1 = np.floor((hi[k] - [self.x0, self.y0] + 0.01) / self.cell).astype(int)
            for cy in range(max(c0[1], 0), min(c1[1], self.ny - 1) + 1):
                for cx in range(max(c0[0], 0), min(c1[0], self.nx - 1) + 1):
                    cells[cy * self.nx + cx].append(k)
        start = np.zeros(len(cells) + 1, dtype=np.int64)
        start[1:] = np.cumsum([len(c) for c in cells])
        items = np.array([k for c in cells for k in c], dtype=np.int64)
        return start, items

    def cast(self, origins: np.ndarray, angles: np.ndarray, max_range: float) -> np.ndarray:
        """Ranges (B, R) for origins (B, 2) and world ray angles (B, R), m."""
        origins = np.ascontiguousarray(origins, dtype=np.float64).reshape(-1, 2)
        if angles.shape != (origins.shape[0], angles.shape[-1]):
            angles = np.broadcast_to(angles, (origins.shape[0], angles.shape[-1]))
        angles = np.ascontiguousarray(angles, dtype=np.float64)
        out = np.empty(angles.shape)
        cast = pick(_cast_serial, _cast_parallel)
        cast(origins[:, 0].copy(), origins[:, 1].copy(), angles, self.segments, self.discs,
             float(self.x0), float(self.y0), self.cell, self.nx, self.ny, self.seg_start,
             self.seg_items, self.disc_start, self.disc_items, float(max_range), out)
        return out
