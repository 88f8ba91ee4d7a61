"""A pybullet world built from a space: extruded walls, furniture, clutter, floor and lights.

One DIRECT (headless) client per world, disconnected on :meth:`World.close` or leaving a
``with`` block. Procedural spaces are built from their layout's boxes and cylinders; ROS maps
from their occupied cells merged into rectangles, extruded to the wall height. The collision
geometry (:attr:`World.shapes`) is the same set of boxes and cylinders seen from above, so the
laser, the camera and the footprint test agree. World frame: metres, z up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as pb

from neural_rmp.geometry2d import Shapes2D
from neural_rmp.sim.maps.floorplan import FREE, Floorplan
from neural_rmp.sim.maps.generator import stable_seed
from neural_rmp.sim.maps.layout import WALL_HEIGHT, Box, Cylinder

PALETTES = {  # (wall, floor, furniture, clutter) base colours, RGB in [0, 1]
    "warm": ((0.93, 0.89, 0.80), (0.55, 0.40, 0.27), (0.45, 0.30, 0.22), (0.75, 0.35, 0.25)),
    "cool": ((0.85, 0.89, 0.93), (0.50, 0.52, 0.55), (0.25, 0.35, 0.50), (0.30, 0.60, 0.55)),
    "office": ((0.95, 0.95, 0.93), (0.35, 0.38, 0.42), (0.70, 0.70, 0.68), (0.20, 0.45, 0.25)),
    "bright": ((0.98, 0.92, 0.75), (0.75, 0.70, 0.62), (0.60, 0.20, 0.20), (0.20, 0.30, 0.70)),
}


def rectangles_from_grid(blocked: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Cover the True cells of a grid with rectangles (row0, col0, row1, col1), exclusive ends:
    runs along each row, merged downwards while the next row has the same run."""
    rects: list[tuple[int, int, int, int]] = []
    open_runs: dict[tuple[int, int], int] = {}
    h = blocked.shape[0]
    for r in range(h + 1):
        runs = set()
        if r < h:
            row = np.concatenate(([False], blocked[r], [False]))
            edges = np.flatnonzero(row[1:] != row[:-1])
            runs = {(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)}
        for run in list(open_runs):
            if run not in runs:
                rects.append((open_runs.pop(run), run[0], r, run[1]))
        for run in runs:
            open_runs.setdefault(run, r)
    return rects


FLOOR_TEXTURES = ("planks", "tiles", "carpet")
WALL_TEXTURES = ("plaster", "stripes")


def texture_image(kind: str, rgb: tuple[float, float, float], seed: int,
                  size: int = 256) -> np.ndarray:
    """A procedural texture (size, size, 3) uint8 around colour ``rgb``: planks, tiles, carpet
    (floors) or plaster, stripes (walls)."""
    rng = np.random.default_rng(seed)
    shade = np.ones((size, size))
    if kind == "planks":
        planks = 24
        rows = np.arange(size) * planks // size
        shade *= (1.0 + rng.normal(0, 0.08, planks))[rows][:, None]
        shade *= 1.0 + 0.05 * np.sin(np.linspace(0, 60, size))[None, :] * rng.uniform(0.5, 1.0)
        shade[np.diff(rows, prepend=-1) != 0] *= 0.6  # plank seams
    elif kind == "tiles":
        step = size // 16
        grid = np.zeros((size, size), bool)
        grid[::step] = True
        grid[:, ::step] = True
        shade[grid] = 0.7
    elif kind == "stripes":
        shade *= 1.0 + 0.08 * (np.arange(size) // (size // 32) % 2)[None, :]
    shade *= 1.0 + rng.normal(0, 0.06 if kind == "carpet" else 0.02, (size, size))
    image = np.clip(np.asarray(rgb)[None, None, :] * shade[..., None], 0.0, 1.0)
    return (255 * image).astype(np.uint8)


@dataclass(frozen=True)
class Look:
    """Colours of one space (RGB in [0, 1]), its floor and wall textures and light direction."""

    wall: tuple[float, float, float]
    floor: tuple[float, float, float]
    furniture: tuple[float, float, float]
    clutter: tuple[float, float, float]
    light_direction: tuple[float, float, float]
    floor_texture: str = "planks"
    wall_texture: str = "plaster"

    @classmethod
    def for_space(cls, name: str) -> Look:
        rng = np.random.default_rng(stable_seed(f"look/{name}"))
        palette = PALETTES[sorted(PALETTES)[int(rng.integers(len(PALETTES)))]]

        def jitter(c):
            return tuple(float(v) for v in np.clip(np.asarray(c) + rng.normal(0, 0.05, 3), 0, 1))

        light = rng.normal(size=3)
        light[2] = abs(light[2]) + 1.0
        return cls(*(jitter(c) for c in palette), tuple(float(v) for v in light),
                   FLOOR_TEXTURES[int(rng.integers(len(FLOOR_TEXTURES)))],
                   WALL_TEXTURES[int(rng.integers(len(WALL_TEXTURES)))])


class World:
    """pybullet scene of one space; ``shapes`` is its 2-D collision geometry."""

    def __init__(self, floorplan: Floorplan, boxes: list[Box] | None = None,
                 cylinders: list[Cylinder] | None = None, name: str | None = None,
                 style: str | None = None) -> None:
        """``style`` names another visual style (colours, textures, light) of the same
        geometry; None is the space's own look."""
        self.floorplan = floorplan
        self.name = name or floorplan.name
        self.style = style
        self.look = Look.for_space(self.name if style is None else f"{self.name}/style/{style}")
        if boxes is None:
            boxes = self._boxes_from_grid(floorplan)
            cylinders = []
        self.boxes = list(boxes)
        self.cylinders = list(cylinders or [])
        self.client = pb.connect(pb.DIRECT)
        try:
            self._build()
        except Exception:
            self.close()
            raise
        self.shapes = Shapes2D(
            np.concatenate([_box_edges(b) for b in self.boxes]) if self.boxes
            else np.zeros((0, 2, 2)),
            np.array([[c.cx, c.cy, c.radius] for c in self.cylinders]).reshape(-1, 3))

    @property
    def raycaster(self):
        """The world's grid-accelerated 2-D ray caster (built on first use)."""
        if getattr(self, "_raycaster", None) is None:
            from neural_rmp.sim.world.raycast import GridRayCaster

            self._raycaster = GridRayCaster(self.shapes)
        return self._raycaster

    @classmethod
    def from_space(cls, space, style: str | None = None) -> World:
        """Build from a :class:`neural_rmp.sim.spaces.Space` (``style``: see :class:`World`)."""
        layout = space.layout
        if layout is None:
            return cls(space.floorplan, name=space.name, style=style)
        return cls(space.floorplan, layout.boxes, layout.cylinders, name=space.name,
                   style=style)

    @staticmethod
    def _boxes_from_grid(plan: Floorplan) -> list[Box]:
        res = plan.resolution
        ox, oy, yaw = plan.origin
        if yaw != 0.0:
            raise ValueError(f"{plan.source or plan.name}: maps with a rotated origin (yaw "
                             f"{yaw}) are not supported by the pybullet world yet")
        boxes = []
        for r0, c0, r1, c1 in rectangles_from_grid(plan.grid != FREE):
            boxes.append(Box(ox + 0.5 * (c0 + c1) * res, oy + 0.5 * (r0 + r1) * res,
                             (c1 - c0) * res, (r1 - r0) * res, 0.0, WALL_HEIGHT, "wall"))
        return boxes

    def _build(self) -> None:
        cid = self.client
        pb.configureDebugVisualizer(pb.COV_ENABLE_GUI, 0, physicsClientId=cid)
        x0, x1, y0, y1 = self.floorplan.extent
        half = [0.5 * (x1 - x0) + 1.0, 0.5 * (y1 - y0) + 1.0, 0.01]
        floor = self._body(pb.GEOM_BOX, {"halfExtents": half},
                           [0.5 * (x0 + x1), 0.5 * (y0 + y1), -0.01], 0.0, (1, 1, 1, 1),
                           collide=False)
        seed = stable_seed(f"texture/{self.name}")
        self._apply_texture(floor, texture_image(self.look.floor_texture, self.look.floor, seed))
        wall_texture = texture_image(self.look.wall_texture, self.look.wall, seed + 1)
        wall_id = None
        for box in self.boxes:
            colour = {"wall": (1.0, 1.0, 1.0), "furniture": self.look.furniture}.get(
                box.kind, self.look.clutter)
            body = self._body(pb.GEOM_BOX, {"halfExtents": [box.sx / 2, box.sy / 2,
                                                            box.height / 2]},
                              [box.cx, box.cy, box.height / 2], box.yaw, (*colour, 1.0))
            if box.kind == "wall":
                wall_id = self._apply_texture(body, wall_texture, wall_id)
        for cyl in self.cylinders:
            self._body(pb.GEOM_CYLINDER, {"radius": cyl.radius, "height": cyl.height},
                       [cyl.cx, cyl.cy, cyl.height / 2], 0.0, (*self.look.clutter, 1.0))

    def _apply_texture(self, body: int, image: np.ndarray, texture_id: int | None = None) -> int:
        """Give a body a texture (loaded once per world from a temporary PNG)."""
        if texture_id is None:
            import tempfile

            import cv2

            with tempfile.TemporaryDirectory() as tmp:
                path = f"{tmp}/texture.png"
                cv2.imwrite(path, cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
                texture_id = pb.loadTexture(path, physicsClientId=self.client)
        pb.changeVisualShape(body, -1, textureUniqueId=texture_id, physicsClientId=self.client)
        return texture_id

    def _body(self, geom, dims, position, yaw, rgba, collide=True) -> int:
        cid = self.client
        visual_dims = dict(dims)
        if geom == pb.GEOM_CYLINDER:
            visual_dims = {"radius": dims["radius"], "length": dims["height"]}
        visual = pb.createVisualShape(geom, rgbaColor=rgba, physicsClientId=cid, **visual_dims)
        collision = pb.createCollisionShape(geom, physicsClientId=cid, **dims) if collide else -1
        return pb.createMultiBody(0, collision, visual, position,
                                  pb.getQuaternionFromEuler([0, 0, yaw]), physicsClientId=cid)

    def close(self) -> None:
        """Disconnect the pybullet client (idempotent)."""
        if getattr(self, "client", None) is not None and pb.isConnected(self.client):
            pb.disconnect(self.client)
        self.client = None

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:  # a forgotten world must not leak its client
        try:
            self.close()
        except Exception:
            pass


def _box_edges(box: Box) -> np.ndarray:
    corners = box.corners()
    return np.stack((corners, np.roll(corners, -1, axis=0)), axis=1)
