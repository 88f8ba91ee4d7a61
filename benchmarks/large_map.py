"""A 60 m × 60 m office floor and its SLAM-style map: the large-map worst case of the benchmarks.

    python benchmarks/large_map.py [--out data/maps]

The floor: three long corridors (2 m) across it joined by a spine, rows of offices (5–7 m
wide) on both sides of each corridor with a 1 m door each and desks along their walls, and
one open-plan hall with columns. Its SLAM-style map is drawn by the package's ``slam`` pipeline
at 0.10 m (the real office map's kind: ragged walls, specks, rays of unknown space). Both are
written as ROS maps under ``--out`` (default data/maps, as the SLAM corpora are) and reused
when present.
"""

from __future__ import annotations

import argparse
import itertools
from pathlib import Path

import numpy as np

from neural_rmp.sim.maps.floorplan import FREE, OCCUPIED, Floorplan
from neural_rmp.sim.maps.rosmap import read_ros_map, write_ros_map
from neural_rmp.sim.slam import SlamStyle, draw_slam_map
from neural_rmp.sim.spaces import Space

SIZE = 60.0          # m, each side
RESOLUTION = 0.05    # m per cell of the floor as built
CORRIDORS = (9.5, 30.0, 50.5)  # m, the corridors' centre lines (y)
CORRIDOR = 2.0       # m wide
SPINE = 30.0         # m, the spine corridor's centre line (x)
HALL = (0.0, 14.0, 0.0, 8.5)  # m (x0, x1, y0, y1): the open-plan hall, below the first corridor
WALL, OUTER = 0.10, 0.15  # m thick
NAME = "large_office_60"
SLAM_NAME = f"slam_{NAME}_10"


def office_floor(seed: int = 0) -> Floorplan:
    """The 60 m × 60 m floor as built (0.05 m cells)."""
    rng = np.random.default_rng(seed)
    n = round(SIZE / RESOLUTION)
    grid = np.full((n, n), FREE, dtype=np.int8)

    def cells(v: float) -> int:
        return round(v / RESOLUTION)

    def block(x0: float, x1: float, y0: float, y1: float, value: int = OCCUPIED) -> None:
        grid[cells(y0):cells(y1), cells(x0):cells(x1)] = value

    half = CORRIDOR / 2
    rows = [(0.0, CORRIDORS[0] - half, "top")]  # rows of offices: (y0, y1, door side)
    for below, above in itertools.pairwise(CORRIDORS):
        lo, hi = below + half, above - half
        rows += [(lo, 0.5 * (lo + hi), "bottom"), (0.5 * (lo + hi), hi, "top")]
    rows.append((CORRIDORS[-1] + half, SIZE, "bottom"))
    for r0, r1, side in rows:
        block(0.0, SIZE, r0, r0 + WALL)
        block(0.0, SIZE, r1 - WALL, r1)
        door_y = r1 - WALL if side == "top" else r0
        x = 0.0
        while x < SIZE - 1.0:
            x1 = min(SIZE, x + float(rng.uniform(5.0, 7.0)))
            if SIZE - x1 < 4.0:
                x1 = SIZE
            room(block, rng, x, x1, r0, r1, door_y)
            x = x1
    for y in CORRIDORS:  # open the corridors and the spine again
        block(0.0, SIZE, y - half, y + half, FREE)
    block(SPINE - half, SPINE + half, 0.0, SIZE, FREE)
    hall(block, rng)
    block(0.0, SIZE, 0.0, OUTER)
    block(0.0, SIZE, SIZE - OUTER, SIZE)
    block(0.0, OUTER, 0.0, SIZE)
    block(SIZE - OUTER, SIZE, 0.0, SIZE)
    return Floorplan(grid, RESOLUTION, (0.0, 0.0, 0.0), NAME)


def room(block, rng: np.random.Generator, x0: float, x1: float, y0: float, y1: float,
         door_y: float) -> None:
    """One office [x0, x1] × [y0, y1] m: side walls, a 1 m door in the corridor wall at
    ``door_y``, 1–3 desks along the side walls."""
    block(x0, x0 + WALL, y0, y1)
    block(x1 - WALL, x1, y0, y1)
    door = float(rng.uniform(x0 + 0.8, x1 - 1.8))
    block(x0, x1, door_y, door_y + WALL)
    block(door, door + 1.0, door_y - 0.01, door_y + WALL + 0.01, FREE)
    far_y0, far_y1 = (y0 + 1.2, y1 - 0.3) if door_y <= y0 + 1e-9 else (y0 + 0.3, y1 - 1.2)
    for _ in range(int(rng.integers(1, 4))):
        along_left = rng.random() < 0.5
        dx, dy = 0.8, 1.4
        cx = x0 + WALL + 0.05 if along_left else x1 - WALL - 0.05 - dx
        cy = float(rng.uniform(far_y0, max(far_y0, far_y1 - dy)))
        block(cx, cx + dx, cy, cy + dy)


def hall(block, rng: np.random.Generator) -> None:
    """The open-plan hall: no partitions, a grid of 0.4 m columns, a few desk clusters."""
    x0, x1, y0, y1 = HALL
    block(x0, x1, y0, y1, FREE)
    for cx in np.arange(x0 + 3.0, x1 - 1.0, 4.0):
        for cy in np.arange(y0 + 2.5, y1 - 1.0, 3.0):
            block(cx - 0.2, cx + 0.2, cy - 0.2, cy + 0.2)
    for _ in range(4):
        cx, cy = float(rng.uniform(x0 + 1.5, x1 - 3.5)), float(rng.uniform(y0 + 1.0, y1 - 2.5))
        if np.all(np.abs((np.array([cx + 1.0, cy + 0.6]) - [x0 + 3.0, y0 + 2.5]) % [4.0, 3.0])
                  > 0.8):
            block(cx, cx + 2.0, cy, cy + 1.2)


def large_slam_map(out: Path = Path("data/maps")) -> Path:
    """The ROS map YAML of the floor's SLAM-style map (0.10 m), drawn on first use."""
    truth_path, slam_path = out / f"{NAME}.yaml", out / f"{SLAM_NAME}.yaml"
    if slam_path.is_file():
        return slam_path
    if not truth_path.is_file():
        out.mkdir(parents=True, exist_ok=True)
        write_ros_map(office_floor(), truth_path)
    truth = Space(NAME, "map", "map", map_path=str(truth_path))
    style = SlamStyle(resolution=0.10, stops=160, seed=0)
    write_ros_map(draw_slam_map(truth, style, SLAM_NAME), slam_path)
    read_ros_map(slam_path)  # what was written reads back
    return slam_path


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("data/maps"))
    args = parser.parse_args(argv)
    print(large_slam_map(args.out))


if __name__ == "__main__":
    main()
