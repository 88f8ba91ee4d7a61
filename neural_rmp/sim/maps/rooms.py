"""Room partitions and doors of the procedural building types (``neural_rmp.sim.maps.generator``).

Homes are a binary space partition of an outline (sometimes L-shaped) into rooms; offices and
corridor wings are rooms on both sides of a corridor; halls are a large open room with a strip
of small rooms; open-plan offices a large floor with a strip of meeting rooms; labs a binary
space partition into rooms of 3.5 m and more. Doors join rooms along a random spanning tree of
their adjacency plus a few extra ones; in a corridor wing every room opens onto the corridor.
Rooms are rectangles (x0, y0, x1, y1), metres; the draws are made in a fixed order, so the same
generator gives the same building.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from neural_rmp.sim.maps.layout import Door

DOOR_WIDTH = (0.7, 1.2)  # m, the range of door widths
DOOR_MODE = 1.0  # m, the most common door width (interior doors of homes and offices)


@dataclass(frozen=True)
class Split:
    """A wall between rooms."""

    axis: str  # "x": the wall runs along x (constant y); "y": along y (constant x)
    at: float
    start: float
    end: float


def partition(style: str, rng: np.random.Generator):
    """(rooms, splits, bounds, outside) of a building of ``style``."""
    return {"home": _home_rooms, "office": _office_rooms, "hall": _hall_rooms,
            "corridor": _corridor_rooms, "openplan": _openplan_rooms,
            "lab": _lab_rooms}[style](rng)


def place_doors(style: str, rooms, rng: np.random.Generator) -> list[Door]:
    """The doors of a building of ``style`` with ``rooms``."""
    if style == "corridor":
        return _corridor_doors(rooms, rng)
    return _tree_doors(rooms, rng, extra=0.25 if style != "office" else 0.15)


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
        splits.append(Split("y", c, y0, y1))
        _bsp((x0, y0, c, y1), rng, min_room, max_area, splits, rooms)
        _bsp((c, y0, x1, y1), rng, min_room, max_area, splits, rooms)
    else:
        c = _snap(y0 + h * rng.uniform(0.35, 0.65))
        c = min(max(c, y0 + min_room), y1 - min_room)
        splits.append(Split("x", c, x0, x1))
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
        splits.append(Split("y", w - cw, 0.0, h - ch))  # the cut's walls are drawn separately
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
    splits = [Split("x", yc, 0.0, w), Split("x", yc + corridor, 0.0, w)]
    for y0, y1 in ((0.0, yc), (yc + corridor, h)):
        x = 0.0
        while x < w - 0.1:
            width = _snap(rng.uniform(*room_width))
            if w - (x + width) < last_min:
                width = w - x
            rooms.append((x, y0, x + width, y1))
            if x + width < w - 0.01:
                splits.append(Split("y", x + width, y0, y1))
            x += width
    return rooms, splits, (0.0, 0.0, w, h), []


def _hall_rooms(rng):
    w, h = _snap(rng.uniform(12.0, 18.0)), _snap(rng.uniform(9.0, 13.0))
    side = _snap(rng.uniform(3.0, 4.0))  # a strip of small rooms (offices, storage) on one side
    rooms = [(0.0, 0.0, w - side, h)]
    splits = [Split("y", w - side, 0.0, h)]
    y = 0.0
    while y < h - 0.1:
        depth = _snap(rng.uniform(2.8, 4.0))
        if h - (y + depth) < 2.5:
            depth = h - y
        rooms.append((w - side, y, w, y + depth))
        if y + depth < h - 0.01:
            splits.append(Split("x", y + depth, w - side, w))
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
    splits = [Split("x", h - strip, 0.0, w)]
    x = 0.0
    while x < w - 0.1:
        width = _snap(rng.uniform(3.0, 5.0))
        if w - (x + width) < 3.0:
            width = w - x
        rooms.append((x, h - strip, x + width, h))
        if x + width < w - 0.01:
            splits.append(Split("y", x + width, h - strip, h))
        x += width
    return rooms, splits, (0.0, 0.0, w, h), []


def _lab_rooms(rng):
    """Lab rooms: a binary space partition into rooms of 3.5 m and more."""
    w, h = _snap(rng.uniform(14.0, 20.0)), _snap(rng.uniform(10.0, 14.0))
    rooms, splits = [], []
    _bsp((0.0, 0.0, w, h), rng, 3.5, 40.0, splits, rooms)
    return rooms, splits, (0.0, 0.0, w, h), []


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


def _tree_doors(rooms, rng, extra: float) -> list[Door]:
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


