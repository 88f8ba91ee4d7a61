"""Buildings drawn by hand as shapes, rendered into ROS map_server maps: maps drawn differently
from the procedural generator (walls of any angle and thickness, curved walls, pillars, rotated
clutter, open areas), for out-of-distribution evaluation.

    python -m neural_rmp.sim.maps.drawn conf/drawn/loft.yaml --out maps/   # maps/loft.yaml + .png

``spaces=drawn`` (or ``drawn_NAME``) evaluates on every drawing in ``conf/drawn/``.

A drawing (YAML, metres, world frame x right, y up, angles in degrees):

    name: loft
    resolution: 0.05          # m per cell
    size: [24.0, 16.0]        # m: the map's extent from (0, 0); cells outside every outline
                              # are unknown
    outline: [[0, 0], [24, 0], [24, 16], [0, 16]]   # the building's inside (a polygon)
    walls:                    # polylines, each with its thickness
      - {points: [[8, 0], [8, 6]], thickness: 0.15}
    boxes: [[x, y, width, depth, angle]]             # furniture and clutter, centred at x, y
    circles: [[x, y, radius]]                        # pillars, bins, plants
    arcs: [[x, y, radius, from_angle, to_angle, thickness]]   # curved walls

The outline's border is drawn as a wall of ``outline_thickness`` m (default 0.2). A drawing is
data: it is read with the safe YAML loader within the size limits of :mod:`neural_rmp.limits`.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import yaml

from neural_rmp.config import one_line
from neural_rmp.limits import MAX_MAP_CELLS, UnsafeYAML, load_yaml
from neural_rmp.sim.maps.floorplan import FREE, OCCUPIED, UNKNOWN, Floorplan, FloorplanError
from neural_rmp.sim.maps.rosmap import write_ros_map

MAX_SHAPES = 5000  # shapes of one kind in one drawing
ARC_STEP = 5.0     # deg between the points of a drawn arc


def _numbers(value: Any, count: int | None, where: str, path: str) -> list[float]:
    """A list of ``count`` finite numbers (any count for None)."""
    if not isinstance(value, (list, tuple)) or (count is not None and len(value) != count):
        raise FloorplanError(f"{path}: {where} must be a list of {count or 'some'} numbers, "
                             f"got {value!r}"[:300])
    try:
        out = [float(v) for v in value]
    except (TypeError, ValueError):
        raise FloorplanError(f"{path}: {where} must hold numbers, got {value!r}"[:300]) from None
    if not all(math.isfinite(v) for v in out):
        raise FloorplanError(f"{path}: {where} must be finite, got {value!r}"[:300])
    return out


def _shapes(drawing: Mapping, key: str, width: int, path: str) -> list[list[float]]:
    rows = drawing.get(key) or []
    if not isinstance(rows, list) or len(rows) > MAX_SHAPES:
        raise FloorplanError(f"{path}: {key} must be a list of at most {MAX_SHAPES} entries")
    return [_numbers(row, width, f"{key}[{i}]", path) for i, row in enumerate(rows)]


def _points(value: Any, where: str, path: str) -> np.ndarray:
    if not isinstance(value, list) or not 2 <= len(value) <= MAX_SHAPES:
        raise FloorplanError(f"{path}: {where} must be a list of 2 to {MAX_SHAPES} [x, y] points")
    return np.array([_numbers(p, 2, f"{where}[{i}]", path) for i, p in enumerate(value)])


def render_drawing(drawing: Mapping[str, Any], source: str = "drawing") -> Floorplan:
    """The occupancy grid of a drawing (module docstring): free inside the outline, occupied
    where a wall, box, circle or arc is drawn, unknown outside."""
    if not isinstance(drawing, Mapping):
        raise FloorplanError(f"{source}: a drawing must be a mapping of keys")
    name = str(drawing.get("name", Path(source).stem))
    resolution = _numbers([drawing.get("resolution", 0.05)], 1, "resolution", source)[0]
    if not 0.01 <= resolution <= 1.0:
        raise FloorplanError(f"{source}: resolution must lie in [0.01, 1] m, got {resolution}")
    size_x, size_y = _numbers(drawing.get("size"), 2, "size", source)
    cols, rows = math.ceil(size_x / resolution), math.ceil(size_y / resolution)
    if not (2 <= cols and 2 <= rows) or cols * rows > MAX_MAP_CELLS:
        raise FloorplanError(f"{source}: size {size_x} × {size_y} m at {resolution} m is "
                             f"{cols} × {rows} cells (2 … {MAX_MAP_CELLS} cells allowed)")
    thickness = _numbers([drawing.get("outline_thickness", 0.2)], 1, "outline_thickness",
                         source)[0]

    def cells(xy: np.ndarray) -> np.ndarray:
        """Points (..., 2) m → OpenCV pixel coordinates (x = column, y = row), int32."""
        return np.round(np.asarray(xy) / resolution - 0.5).astype(np.int32)

    def width(metres: float) -> int:
        return max(1, round(metres / resolution))

    grid = np.full((rows, cols), UNKNOWN, np.int8)
    inside = np.zeros((rows, cols), np.uint8)
    outline = _points(drawing.get("outline"), "outline", source)
    cv2.fillPoly(inside, [cells(outline)], 1)
    walls = np.zeros((rows, cols), np.uint8)
    cv2.polylines(walls, [cells(outline)], True, 1, width(thickness))
    for i, wall in enumerate(drawing.get("walls") or []):
        if not isinstance(wall, Mapping):
            raise FloorplanError(f"{source}: walls[{i}] must be {{points: [...], thickness: m}}")
        line = _points(wall.get("points"), f"walls[{i}].points", source)
        wide = _numbers([wall.get("thickness", 0.1)], 1, f"walls[{i}].thickness", source)[0]
        cv2.polylines(walls, [cells(line)], False, 1, width(wide))
    for x, y, w, d, angle in _shapes(drawing, "boxes", 5, source):
        corners = cv2.boxPoints(((x, y), (w, d), angle))
        cv2.fillPoly(walls, [cells(corners)], 1)
    for x, y, r in _shapes(drawing, "circles", 3, source):
        cv2.circle(walls, tuple(int(v) for v in cells([x, y])), max(1, round(r / resolution)),
                   1, -1)
    for x, y, r, start, stop, wide in _shapes(drawing, "arcs", 6, source):
        turns = np.deg2rad(np.arange(start, stop + 1e-9, ARC_STEP))
        arc = np.stack((x + r * np.cos(turns), y + r * np.sin(turns)), -1)
        cv2.polylines(walls, [cells(arc)], False, 1, width(wide))
    grid[inside > 0] = FREE
    grid[walls > 0] = OCCUPIED
    return Floorplan(grid, resolution, (0.0, 0.0, 0.0), name=name, source=source)


def read_drawing(path: str | Path) -> Floorplan:
    """A drawing file rendered (:func:`render_drawing`); errors name the file."""
    path = Path(path)
    if not path.is_file():
        raise FloorplanError(f"{path}: drawing file does not exist")
    try:
        drawing = load_yaml(path.read_bytes(), str(path))
    except UnsafeYAML as exc:
        raise FloorplanError(str(exc)) from None
    except yaml.YAMLError as exc:
        raise FloorplanError(f"{path}: not valid YAML ({one_line(exc)})") from None
    return render_drawing(drawing, str(path))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("drawings", nargs="+", help="drawing YAML files")
    parser.add_argument("--out", default=None, help="directory (default: each drawing's own)")
    args = parser.parse_args(argv)
    for item in args.drawings:
        plan = read_drawing(item)
        directory = Path(args.out) if args.out else Path(item).parent
        directory.mkdir(parents=True, exist_ok=True)
        written = write_ros_map(plan, directory / f"{plan.name}.yaml", image_format="png")
        free = 100.0 * float((plan.grid == FREE).mean())
        print(f"{written}: {plan.grid.shape[1]} × {plan.grid.shape[0]} cells, {free:.0f} % free")


if __name__ == "__main__":
    main()
