"""Procedural indoor spaces: homes, offices and halls with doors, furniture and clutter, and
three building types the train and holdout spaces never use: corridor wings, open-plan offices
and labs.

Deterministic: the same name and style give the same layout (the seed is a hash of the name).
Homes are a binary space partition of an outline (sometimes L-shaped) into rooms; offices are
rooms on both sides of a corridor; halls are large open rooms with columns and shelving.
Corridor wings are a long corridor (26–36 m) with a row of narrow rooms on both sides, each
with its own door onto it; open-plan offices are one large floor of desk clusters (2 × 2 or
2 × 3 desks) in a grid of aisles, with columns and a strip of meeting rooms; labs are rooms
with benches along the walls, island benches and dense small clutter (stools, carts). Rooms
are joined by doors 0.7–1.2 m wide along a random spanning tree plus a few extra doors, so
there are loops and dead ends. Furniture stands against walls and clutter in the open, never in
front of a door; an item that would cut the free space (eroded by ``min_passage``/2) into
pieces is dropped, so every room stays reachable through passages at least ``min_passage`` wide.
"""

from __future__ import annotations

import hashlib

import cv2
import numpy as np

from neural_rmp.sim.maps.floorplan import FREE
from neural_rmp.sim.maps.layout import Box, Cylinder, Layout
from neural_rmp.sim.maps.rooms import partition, place_doors

STYLES = ("home", "office", "hall", "corridor", "openplan", "lab")
INNER_WALL = 0.10  # m
OUTER_WALL = 0.15  # m
DOOR_CLEARANCE = 0.8  # m kept free on both sides of a door


def stable_seed(name: str) -> int:
    """A seed from a name that does not change between runs or machines."""
    return int.from_bytes(hashlib.sha256(name.encode()).digest()[:8], "little")


def generate(name: str, style: str, min_passage: float = 0.55) -> Layout:
    """The layout of space ``name`` in ``style`` (one of :data:`STYLES`)."""
    if style not in STYLES:
        raise ValueError(f"unknown space style {style!r}; expected one of {STYLES}")
    rng = np.random.default_rng(stable_seed(f"{style}/{name}"))
    rooms, splits, bounds, outside = partition(style, rng)
    doors = place_doors(style, rooms, rng)
    layout = Layout(bounds=bounds, rooms=rooms, doors=doors, outside=outside)
    layout.boxes.extend(_walls(bounds, splits, doors, outside))
    placed = _desk_clusters(layout, rng, rooms[0], min_passage) if style == "openplan" else []
    _furnish(layout, rng, style, min_passage, placed)
    return layout


DESK = (1.4, 0.8)   # m, one desk's width and depth
AISLE = (1.2, 1.6)  # m between desk clusters


def _desk_clusters(layout: Layout, rng: np.random.Generator, room, min_passage: float
                   ) -> list[np.ndarray]:
    """Desk clusters (2 rows of 2 or 3 desks back to back) on a grid of aisles over the open
    floor ``room``, one grid place in five left empty, columns at the aisle crossings; an
    item that would cut the free space is dropped (:func:`_free_components_ok`). Returns the
    corners of what was placed."""
    placed: list[np.ndarray] = []
    rx0, ry0, rx1, ry1 = room
    per_row = int(rng.integers(2, 4))
    size = np.array([per_row * DESK[0], 2 * DESK[1]])
    aisle = rng.uniform(*AISLE)
    pitch = size + aisle
    margin = 1.4
    nx = int((rx1 - rx0 - 2 * margin + aisle) // pitch[0])
    ny = int((ry1 - ry0 - 2 * margin + aisle) // pitch[1])
    if nx < 1 or ny < 1:
        return placed
    x0 = rx0 + 0.5 * (rx1 - rx0 - (nx * pitch[0] - aisle))
    y0 = ry0 + 0.5 * (ry1 - ry0 - (ny * pitch[1] - aisle))
    for i in range(nx):
        for j in range(ny):
            if rng.random() < 0.2:
                continue
            cx, cy = x0 + i * pitch[0] + size[0] / 2, y0 + j * pitch[1] + size[1] / 2
            box = Box(cx, cy, size[0], size[1], 0.0, 0.75, "furniture")
            if _near_door(layout, box.corners()):
                continue
            _place(layout, box, min_passage, placed)
    for i in range(1, nx):
        for j in range(1, ny, 2):
            cx, cy = x0 + i * pitch[0] - aisle / 2, y0 + j * pitch[1] - aisle / 2
            _place(layout, Box(cx, cy, 0.4, 0.4, 0.0, 2.5, "clutter"), min_passage, placed)
    return placed


def _place(layout: Layout, item: Box | Cylinder, min_passage: float,
           placed: list[np.ndarray]) -> bool:
    """Add ``item`` unless it would cut the free space; its corners go to ``placed``."""
    target = layout.cylinders if isinstance(item, Cylinder) else layout.boxes
    target.append(item)
    if not _free_components_ok(layout, min_passage):
        target.pop()
        return False
    if isinstance(item, Cylinder):
        placed.append(np.array([[item.cx - item.radius, item.cy - item.radius],
                                [item.cx + item.radius, item.cy + item.radius]]))
    else:
        placed.append(item.corners())
    return True


def _island(layout: Layout, rng: np.random.Generator, room, min_passage: float,
            placed: list[np.ndarray]) -> None:
    """A lab's island bench (2–3 m × 1.2–1.5 m) in the middle of a room of 4.5 m or more
    each way, along its longer side."""
    rx0, ry0, rx1, ry1 = room
    if min(rx1 - rx0, ry1 - ry0) < 4.5:
        return
    length, depth = rng.uniform(2.0, 3.0), rng.uniform(1.2, 1.5)
    along_x = rx1 - rx0 >= ry1 - ry0
    box = Box(0.5 * (rx0 + rx1), 0.5 * (ry0 + ry1), length if along_x else depth,
              depth if along_x else length, 0.0, 0.9, "furniture")
    if not _overlaps(placed, box.corners(), 0.6):
        _place(layout, box, min_passage, placed)


# --- walls -------------------------------------------------------------------------------------

def _walls(bounds, splits, doors, outside) -> list[Box]:
    x0, y0, x1, y1 = bounds
    segments = [(s.axis, s.at, s.start, s.end, INNER_WALL) for s in splits]
    if outside:
        cx0, cy0, _, _ = outside[0]
        segments += [("x", y0, x0, x1, OUTER_WALL), ("y", x0, y0, y1, OUTER_WALL),
                     ("x", y1, x0, cx0, OUTER_WALL), ("y", x1, y0, cy0, OUTER_WALL),
                     ("x", cy0, cx0, x1, OUTER_WALL), ("y", cx0, cy0, y1, OUTER_WALL)]
    else:
        segments += [("x", y0, x0, x1, OUTER_WALL), ("x", y1, x0, x1, OUTER_WALL),
                     ("y", x0, y0, y1, OUTER_WALL), ("y", x1, y0, y1, OUTER_WALL)]
    boxes = []
    for axis, at, start, end, thick in segments:
        gaps = sorted((d.x if axis == "x" else d.y, d.width) for d in doors
                      if d.axis == axis and abs((d.y if axis == "x" else d.x) - at) < 1e-6
                      and start - 1e-6 <= (d.x if axis == "x" else d.y) <= end + 1e-6)
        cursor = start - thick / 2
        pieces = []
        for centre, width in gaps:
            pieces.append((cursor, centre - width / 2))
            cursor = centre + width / 2
        pieces.append((cursor, end + thick / 2))
        for a, b in pieces:
            if b - a > 1e-3:
                mid = 0.5 * (a + b)
                if axis == "x":
                    boxes.append(Box(mid, at, b - a, thick))
                else:
                    boxes.append(Box(at, mid, thick, b - a))
    return boxes


# --- furniture and clutter -------------------------------------------------------------------

FURNITURE = {  # (length along the wall, depth) ranges in m, height m
    "home": [((1.9, 2.1), (1.4, 1.8), 0.5), ((1.6, 2.2), (0.8, 0.95), 0.8),
             ((0.8, 1.6), (0.45, 0.6), 1.9), ((1.2, 2.4), (0.6, 0.65), 0.9),
             ((0.6, 1.0), (0.4, 0.5), 0.7), ((1.0, 1.4), (0.5, 0.6), 0.5)],
    "office": [((1.2, 1.6), (0.7, 0.8), 0.75), ((0.8, 1.8), (0.4, 0.45), 1.8),
               ((1.8, 2.4), (0.9, 1.1), 0.75), ((0.5, 0.9), (0.5, 0.6), 1.2)],
    "hall": [((2.0, 4.0), (0.6, 1.0), 2.2), ((1.2, 2.0), (0.8, 1.2), 1.0),
             ((0.8, 1.2), (0.8, 1.2), 1.2)],
    "corridor": [((1.2, 1.6), (0.7, 0.8), 0.75), ((0.8, 1.8), (0.4, 0.45), 1.8),
                 ((0.5, 0.9), (0.5, 0.6), 1.2)],
    "openplan": [((0.8, 1.8), (0.4, 0.45), 1.8), ((1.8, 2.4), (0.9, 1.1), 0.75),
                 ((0.5, 0.9), (0.5, 0.6), 1.2)],
    "lab": [((1.5, 3.5), (0.75, 0.9), 0.9), ((1.5, 3.5), (0.75, 0.9), 0.9),
            ((0.8, 1.2), (0.5, 0.6), 2.0), ((0.6, 1.0), (0.6, 0.8), 1.0)],
}
CLUTTER_AREA = {"hall": 14.0, "lab": 3.0, "openplan": 16.0}  # m² per clutter item (else 10)
CLUTTER_GAP = {"lab": 0.1}  # m kept between clutter and other items (else 0.3)


def room_anchors(layout: Layout, plan, labels: np.ndarray) -> list[tuple[float, float]] | None:
    """One point per room in its largest labelled piece, and the door centres (world, m);
    None when a room has no labelled cell at all."""
    anchors = [(d.x, d.y) for d in layout.doors]
    for rx0, ry0, rx1, ry1 in layout.rooms:
        cells = plan.world_to_cell(np.array([[rx0 + 0.3, ry0 + 0.3], [rx1 - 0.3, ry1 - 0.3]]))
        (r0, c0), (r1, c1) = np.maximum(cells, 0)
        window = labels[r0:r1 + 1, c0:c1 + 1]
        present, sizes = np.unique(window[window > 0], return_counts=True)
        if present.size == 0:
            return None
        rows, cols = np.nonzero(window == present[int(np.argmax(sizes))])
        anchors.append(tuple(plan.cell_to_world(np.array([rows[0] + r0, cols[0] + c0]))))
    return anchors


def connected_at(layout: Layout, plan, clearance: np.ndarray, radius: float) -> bool:
    """Whether all rooms and doors share one component of {clearance ≥ radius}."""
    passable = (clearance >= radius).astype(np.uint8)
    _, labels = cv2.connectedComponents(passable, connectivity=8)
    anchors = room_anchors(layout, plan, labels)
    if anchors is None:
        return False
    ids = {int(labels[tuple(plan.world_to_cell(np.array(a)))]) for a in anchors}
    return len(ids) == 1 and 0 not in ids


def clearance_map(plan) -> np.ndarray:
    """Distance from each free cell centre to the nearest blocked cell, m."""
    free = (plan.grid == FREE).astype(np.uint8)
    return cv2.distanceTransform(free, cv2.DIST_L2, 5) * plan.resolution


def _free_components_ok(layout: Layout, min_passage: float, resolution: float = 0.05) -> bool:
    """Every room and door stays in one component of the free space eroded by min_passage/2."""
    plan = layout.rasterise(resolution)
    return connected_at(layout, plan, clearance_map(plan), min_passage / 2)


def _near_door(layout: Layout, corners: np.ndarray) -> bool:
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    for d in layout.doors:
        half = d.width / 2 + 0.15
        if d.axis == "x":
            dlo = np.array([d.x - half, d.y - DOOR_CLEARANCE])
            dhi = np.array([d.x + half, d.y + DOOR_CLEARANCE])
        else:
            dlo = np.array([d.x - DOOR_CLEARANCE, d.y - half])
            dhi = np.array([d.x + DOOR_CLEARANCE, d.y + half])
        if np.all(lo < dhi) and np.all(dlo < hi):
            return True
    return False


def _overlaps(placed: list[np.ndarray], corners: np.ndarray, gap: float) -> bool:
    lo, hi = corners.min(axis=0) - gap, corners.max(axis=0) + gap
    return any(np.all(lo < p.max(axis=0)) and np.all(p.min(axis=0) < hi) for p in placed)


def _furnish(layout: Layout, rng: np.random.Generator, style: str, min_passage: float,
             placed: list[np.ndarray] | None = None) -> None:
    catalogue = FURNITURE[style]
    placed = [] if placed is None else placed
    for room in layout.rooms:
        rx0, ry0, rx1, ry1 = room
        inset = INNER_WALL / 2 + 0.02
        area = (rx1 - rx0) * (ry1 - ry0)
        if min(rx1 - rx0, ry1 - ry0) < 2.0 and area > 0:  # corridors keep a few plants only
            n_items = 0
        else:
            n_items = int(rng.integers(1, 3 + int(area // 8)))
        for _ in range(n_items):
            (lmin, lmax), (dmin, dmax), height = catalogue[int(rng.integers(len(catalogue)))]
            length, depth = rng.uniform(lmin, lmax), rng.uniform(dmin, dmax)
            side = int(rng.integers(4))
            if side in (0, 1):  # against the bottom or top wall
                if rx1 - rx0 < length + 2 * inset:
                    continue
                cx = rng.uniform(rx0 + inset + length / 2, rx1 - inset - length / 2)
                cy = ry0 + inset + depth / 2 if side == 0 else ry1 - inset - depth / 2
                box = Box(cx, cy, length, depth, 0.0, height, "furniture")
            else:
                if ry1 - ry0 < length + 2 * inset:
                    continue
                cy = rng.uniform(ry0 + inset + length / 2, ry1 - inset - length / 2)
                cx = rx0 + inset + depth / 2 if side == 2 else rx1 - inset - depth / 2
                box = Box(cx, cy, depth, length, 0.0, height, "furniture")
            corners = box.corners()
            if _near_door(layout, corners) or _overlaps(placed, corners, 0.05):
                continue
            layout.boxes.append(box)
            if _free_components_ok(layout, min_passage):
                placed.append(corners)
            else:
                layout.boxes.pop()
        if style == "lab":
            _island(layout, rng, room, min_passage, placed)
        _clutter(layout, rng, room, placed, min_passage, style)


def _clutter(layout, rng, room, placed, min_passage, style) -> None:
    rx0, ry0, rx1, ry1 = room
    area = (rx1 - rx0) * (ry1 - ry0)
    count = int(rng.poisson(area / CLUTTER_AREA.get(style, 10.0)))
    for _ in range(count):
        margin = 0.3
        if rx1 - rx0 < 2 * margin + 0.2 or ry1 - ry0 < 2 * margin + 0.2:
            return
        cx, cy = rng.uniform(rx0 + margin, rx1 - margin), rng.uniform(ry0 + margin, ry1 - margin)
        if style == "hall" and rng.random() < 0.4:
            size = rng.uniform(0.3, 0.5)
            item = Box(cx, cy, size, size, rng.uniform(0, np.pi), 2.5, "clutter")  # column
            corners = item.corners()
        elif rng.random() < 0.5:
            r = rng.uniform(0.12, 0.3)
            item = Cylinder(cx, cy, r, rng.uniform(0.4, 1.2), "clutter")
            corners = np.array([[cx - r, cy - r], [cx + r, cy + r]])
        else:
            sx, sy = rng.uniform(0.25, 0.7), rng.uniform(0.25, 0.7)
            item = Box(cx, cy, sx, sy, rng.uniform(0, np.pi), rng.uniform(0.3, 0.9), "clutter")
            corners = item.corners()
        if _near_door(layout, corners) or _overlaps(placed, corners, CLUTTER_GAP.get(style, 0.3)):
            continue
        target = layout.cylinders if isinstance(item, Cylinder) else layout.boxes
        target.append(item)
        if _free_components_ok(layout, min_passage):
            placed.append(corners)
        else:
            target.pop()
