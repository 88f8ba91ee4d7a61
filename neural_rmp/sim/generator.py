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
from dataclasses import dataclass

import cv2
import numpy as np

from neural_rmp.sim.floorplan import FREE
from neural_rmp.sim.layout import Box, Cylinder, Door, Layout

STYLES = ("home", "office", "hall", "corridor", "openplan", "lab")
INNER_WALL = 0.10  # m
OUTER_WALL = 0.15  # m
DOOR_WIDTH = (0.7, 1.2)  # m, the range of door widths
DOOR_MODE = 1.0  # m, the most common door width (interior doors of homes and offices)
DOOR_CLEARANCE = 0.8  # m kept free on both sides of a door


def stable_seed(name: str) -> int:
    """A seed from a name that does not change between runs or machines."""
    return int.from_bytes(hashlib.sha256(name.encode()).digest()[:8], "little")


@dataclass(frozen=True)
class _Split:
    axis: str  # "x": the wall runs along x (constant y); "y": along y (constant x)
    at: float
    start: float
    end: float


def generate(name: str, style: str, min_passage: float = 0.55) -> Layout:
    """The layout of space ``name`` in ``style`` (home | office | hall)."""
    if style not in STYLES:
        raise ValueError(f"unknown space style {style!r}; expected one of {STYLES}")
    rng = np.random.default_rng(stable_seed(f"{style}/{name}"))
    if style == "home":
        rooms, splits, bounds, outside = _home_rooms(rng)
    elif style == "office":
        rooms, splits, bounds, outside = _office_rooms(rng)
    elif style == "hall":
        rooms, splits, bounds, outside = _hall_rooms(rng)
    elif style == "corridor":
        rooms, splits, bounds, outside = _corridor_rooms(rng)
    elif style == "openplan":
        rooms, splits, bounds, outside = _openplan_rooms(rng)
    else:
        rooms, splits, bounds, outside = _lab_rooms(rng)
    if style == "corridor":
        doors = _corridor_doors(rooms, rng)
    else:
        doors = _doors(rooms, rng, extra=0.25 if style != "office" else 0.15)
    layout = Layout(bounds=bounds, rooms=rooms, doors=doors, outside=outside)
    layout.boxes.extend(_walls(bounds, splits, doors, outside))
    placed = _desk_clusters(layout, rng, rooms[0], min_passage) if style == "openplan" else []
    _furnish(layout, rng, style, min_passage, placed)
    return layout


# --- room partitions -------------------------------------------------------------------------

def _snap(v: float) -> float:
    return round(v / 0.05) * 0.05


def _bsp(rect, rng, min_room, max_area, splits, rooms) -> None:
    x0, y0, x1, y1 = rect
    w, h = x1 - x0, y1 - y0
    can_x = w >= 2 * min_room
    can_y = h >= 2 * min_room
    if not (can_x or can_y) or (w * h < max_area and rng.random() < 0.35):
        rooms.append(rect)
        return
    cut_x = can_x and (not can_y or rng.random() < w / (w + h))
    if cut_x:  # vertical wall at x = c
        c = _snap(x0 + w * rng.uniform(0.35, 0.65))
        c = min(max(c, x0 + min_room), x1 - min_room)
        splits.append(_Split("y", c, y0, y1))
        _bsp((x0, y0, c, y1), rng, min_room, max_area, splits, rooms)
        _bsp((c, y0, x1, y1), rng, min_room, max_area, splits, rooms)
    else:
        c = _snap(y0 + h * rng.uniform(0.35, 0.65))
        c = min(max(c, y0 + min_room), y1 - min_room)
        splits.append(_Split("x", c, x0, x1))
        _bsp((x0, y0, x1, c), rng, min_room, max_area, splits, rooms)
        _bsp((x0, c, x1, y1), rng, min_room, max_area, splits, rooms)


def _home_rooms(rng):
    w, h = _snap(rng.uniform(9.5, 15.0)), _snap(rng.uniform(7.5, 11.0))
    bounds = (0.0, 0.0, w, h)
    rooms, splits = [], []
    outside = []
    if rng.random() < 0.5:  # L-shaped outline: cut a corner out and partition the rest
        cw, ch = _snap(w * rng.uniform(0.3, 0.45)), _snap(h * rng.uniform(0.3, 0.45))
        outside = [(w - cw, h - ch, w, h)]
        splits.append(_Split("y", w - cw, 0.0, h - ch))  # the cut's walls are drawn separately
        _bsp((0.0, 0.0, w - cw, h), rng, 2.4, 26.0, splits, rooms)
        _bsp((w - cw, 0.0, w, h - ch), rng, 2.4, 26.0, splits, rooms)
    else:
        _bsp(bounds, rng, 2.4, 26.0, splits, rooms)
    return rooms, splits, bounds, outside


def _office_rooms(rng):
    return _rooms_along_corridor(rng, (14.0, 20.0), (8.5, 12.0), (1.3, 1.9), (0.4, 0.55),
                                 (2.8, 5.0), 2.5)


def _rooms_along_corridor(rng, length, depth, corridor, at, room_width, last_min):
    """A corridor along x (width drawn from ``corridor``, its lower side at a fraction ``at`` of
    the depth) with rooms of ``room_width`` on both sides, a last room narrower than
    ``last_min`` merged into its neighbour; rooms[0] is the corridor (ranges in m)."""
    w, h = _snap(rng.uniform(*length)), _snap(rng.uniform(*depth))
    corridor = _snap(rng.uniform(*corridor))
    yc = _snap(h * rng.uniform(*at))
    rooms = [(0.0, yc, w, yc + corridor)]
    splits = [_Split("x", yc, 0.0, w), _Split("x", yc + corridor, 0.0, w)]
    for y0, y1 in ((0.0, yc), (yc + corridor, h)):
        x = 0.0
        while x < w - 0.1:
            width = _snap(rng.uniform(*room_width))
            if w - (x + width) < last_min:
                width = w - x
            rooms.append((x, y0, x + width, y1))
            if x + width < w - 0.01:
                splits.append(_Split("y", x + width, y0, y1))
            x += width
    return rooms, splits, (0.0, 0.0, w, h), []


def _hall_rooms(rng):
    w, h = _snap(rng.uniform(12.0, 18.0)), _snap(rng.uniform(9.0, 13.0))
    side = _snap(rng.uniform(3.0, 4.0))  # a strip of small rooms (offices, storage) on one side
    rooms = [(0.0, 0.0, w - side, h)]
    splits = [_Split("y", w - side, 0.0, h)]
    y = 0.0
    while y < h - 0.1:
        depth = _snap(rng.uniform(2.8, 4.0))
        if h - (y + depth) < 2.5:
            depth = h - y
        rooms.append((w - side, y, w, y + depth))
        if y + depth < h - 0.01:
            splits.append(_Split("x", y + depth, w - side, w))
        y += depth
    return rooms, splits, (0.0, 0.0, w, h), []


def _corridor_rooms(rng):
    """A long corridor with narrow rooms on both sides; rooms[0] is the corridor."""
    return _rooms_along_corridor(rng, (26.0, 36.0), (8.0, 11.0), (1.4, 2.0), (0.42, 0.5),
                                 (2.4, 3.6), 2.4)


def _corridor_doors(rooms, rng) -> list[Door]:
    """A door from every side room onto the corridor (rooms[0]), and one in five neighbouring
    rooms joined by a door of their own."""
    corridor = rooms[0]
    doors = []
    for room in rooms[1:]:
        for other in [corridor] + [r for r in rooms[1:] if r is not room]:
            shared = _shared_edge(room, other)
            if shared is None or shared[3] - shared[2] < DOOR_WIDTH[0] + 0.5:
                continue
            if other is not corridor and (other < room or rng.random() >= 0.2):
                continue
            doors.append(_door_in(shared, rng))
    return doors


def _openplan_rooms(rng):
    """One large open floor (rooms[0]) and a strip of meeting rooms along its top side."""
    w, h = _snap(rng.uniform(16.0, 24.0)), _snap(rng.uniform(12.0, 16.0))
    strip = _snap(rng.uniform(3.0, 3.8))
    rooms = [(0.0, 0.0, w, h - strip)]
    splits = [_Split("x", h - strip, 0.0, w)]
    x = 0.0
    while x < w - 0.1:
        width = _snap(rng.uniform(3.0, 5.0))
        if w - (x + width) < 3.0:
            width = w - x
        rooms.append((x, h - strip, x + width, h))
        if x + width < w - 0.01:
            splits.append(_Split("y", x + width, h - strip, h))
        x += width
    return rooms, splits, (0.0, 0.0, w, h), []


def _lab_rooms(rng):
    """Lab rooms: a binary space partition into rooms of 3.5 m and more."""
    w, h = _snap(rng.uniform(14.0, 20.0)), _snap(rng.uniform(10.0, 14.0))
    rooms, splits = [], []
    _bsp((0.0, 0.0, w, h), rng, 3.5, 40.0, splits, rooms)
    return rooms, splits, (0.0, 0.0, w, h), []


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


# --- doors and walls -------------------------------------------------------------------------

def _shared_edge(a, b):
    """(axis, at, lo, hi) of the wall between two touching rooms, or None."""
    ax0, ay0, ax1, ay1 = a
    bx0, by0, bx1, by1 = b
    for at, ok in ((ax1, abs(ax1 - bx0) < 1e-6), (ax0, abs(ax0 - bx1) < 1e-6)):
        if ok:
            lo, hi = max(ay0, by0), min(ay1, by1)
            if hi - lo > 0:
                return "y", at, lo, hi
    for at, ok in ((ay1, abs(ay1 - by0) < 1e-6), (ay0, abs(ay0 - by1) < 1e-6)):
        if ok:
            lo, hi = max(ax0, bx0), min(ax1, bx1)
            if hi - lo > 0:
                return "x", at, lo, hi
    return None


def _doors(rooms, rng, extra: float) -> list[Door]:
    """Doors along a random spanning tree of the room adjacency, plus some extra ones."""
    edges = []
    for i in range(len(rooms)):
        for j in range(i + 1, len(rooms)):
            shared = _shared_edge(rooms[i], rooms[j])
            if shared and shared[3] - shared[2] >= DOOR_WIDTH[0] + 0.5:
                edges.append((i, j, shared))
    order = rng.permutation(len(edges))
    parent = list(range(len(rooms)))

    def find(k: int) -> int:
        while parent[k] != k:
            parent[k] = parent[parent[k]]
            k = parent[k]
        return k

    doors = []
    for e in order:
        i, j, shared = edges[e]
        joins = find(i) != find(j)
        if joins or rng.random() < extra:
            parent[find(i)] = find(j)
            doors.append(_door_in(shared, rng))
    return doors


def _door_in(shared, rng) -> Door:
    """A door of random width at a random place of the wall ``shared`` (axis, at, lo, hi)."""
    axis, at, lo, hi = shared
    width = _snap(rng.triangular(DOOR_WIDTH[0], DOOR_MODE, DOOR_WIDTH[1]))
    width = min(width, np.floor((hi - lo - 0.5) / 0.05) * 0.05)
    centre = _snap(rng.uniform(lo + 0.25 + width / 2, hi - 0.25 - width / 2))
    x, y = (centre, at) if axis == "x" else (at, centre)
    return Door(x, y, width, axis)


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
