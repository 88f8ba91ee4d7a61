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
from neural_rmp.sim.world.culling import box_groups, merges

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
                 style: str | None = None, culling: str = "auto") -> None:
        """``style`` names another visual style (colours, textures, light) of the same
        geometry; None is the space's own look. ``culling``: how its cameras draw it
        (:mod:`neural_rmp.sim.world.culling`): auto | on | merged | off; ``merged`` (and
        ``auto`` for worlds of at least ``MERGE_MIN_BOXES`` boxes) builds the boxes as bodies of
        up to 16 neighbouring boxes each."""
        self.culling = culling
        self.floorplan = floorplan
        self.name = name or floorplan.name
        self.style = style
        self.look = Look.for_space(self.name if style is None else f"{self.name}/style/{style}")
        if boxes is None:
            boxes = self._boxes_from_grid(floorplan)
            cylinders = []
        self.boxes = list(boxes)
        self.cylinders = list(cylinders or [])
        self.box_groups = box_groups(self.boxes, merges(culling, len(self.boxes)))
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
    def from_space(cls, space, style: str | None = None, culling: str = "auto") -> World:
        """Build from a :class:`neural_rmp.sim.spaces.Space` (``style``, ``culling``: see
        :class:`World`)."""
        layout = space.layout
        if layout is None:
            return cls(space.floorplan, name=space.name, style=style, culling=culling)
        return cls(space.floorplan, layout.boxes, layout.cylinders, name=space.name,
                   style=style, culling=culling)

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
        self.static_bodies: list[int] = []  # the box groups', then the cylinders' bodies
        self.static_colours: list[tuple[float, ...]] = []
        for group in self.box_groups:
            boxes = [self.boxes[k] for k in group]
            colour = {"wall": (1.0, 1.0, 1.0), "furniture": self.look.furniture}.get(
                boxes[0].kind, self.look.clutter)
            if len(boxes) == 1:
                box = boxes[0]
                body = self._body(pb.GEOM_BOX, {"halfExtents": [box.sx / 2, box.sy / 2,
                                                                box.height / 2]},
                                  [box.cx, box.cy, box.height / 2], box.yaw, (*colour, 1.0))
            else:
                body = self._merged_body(boxes, (*colour, 1.0))
            if boxes[0].kind == "wall":
                wall_id = self._apply_texture(body, wall_texture, wall_id)
            self.static_bodies.append(body)
            self.static_colours.append((*colour, 1.0))
        for cyl in self.cylinders:
            body = self._body(pb.GEOM_CYLINDER, {"radius": cyl.radius, "height": cyl.height},
                              [cyl.cx, cyl.cy, cyl.height / 2], 0.0, (*self.look.clutter, 1.0))
            self.static_bodies.append(body)
            self.static_colours.append((*self.look.clutter, 1.0))
        self._drawn = np.ones(len(self.static_bodies), dtype=bool)

    def _merged_body(self, boxes: list[Box], rgba) -> int:
        """One body of up to 16 boxes (pybullet's limit of shapes in one array), at their
        centre."""
        cid = self.client
        ox = float(np.mean([b.cx for b in boxes]))
        oy = float(np.mean([b.cy for b in boxes]))
        shape = {"shapeTypes": [pb.GEOM_BOX] * len(boxes),
                 "halfExtents": [[b.sx / 2, b.sy / 2, b.height / 2] for b in boxes]}
        frames = {"visualFramePositions": [[b.cx - ox, b.cy - oy, b.height / 2] for b in boxes],
                  "visualFrameOrientations": [pb.getQuaternionFromEuler([0, 0, b.yaw])
                                              for b in boxes]}
        visual = pb.createVisualShapeArray(**shape, **frames, physicsClientId=cid)
        collision = pb.createCollisionShapeArray(
            **shape, collisionFramePositions=frames["visualFramePositions"],
            collisionFrameOrientations=frames["visualFrameOrientations"], physicsClientId=cid)
        body = pb.createMultiBody(0, collision, visual, [ox, oy, 0.0], physicsClientId=cid)
        pb.changeVisualShape(body, -1, rgbaColor=rgba, physicsClientId=cid)
        return body

    def static_bounds(self) -> np.ndarray:
        """(N, 4) bounding boxes (x0, y0, x1, y1), m, of :attr:`static_bodies`."""
        corners = [b.corners() for b in self.boxes]
        boxes = [np.concatenate((np.min([corners[k].min(axis=0) for k in g], axis=0),
                                 np.max([corners[k].max(axis=0) for k in g], axis=0)))
                 for g in self.box_groups]
        discs = [[c.cx - c.radius, c.cy - c.radius, c.cx + c.radius, c.cy + c.radius]
                 for c in self.cylinders]
        return np.array(boxes + discs, dtype=float).reshape(-1, 4)

    def occluder_faces(self) -> np.ndarray:
        """(F, 4) edges (x0, y0, x1, y1), m, counter-clockwise around each box as tall as the
        tallest body: seen from below their top, they hide everything behind them."""
        heights = [b.height for b in self.boxes] + [c.height for c in self.cylinders]
        if not heights:
            return np.zeros((0, 4))
        tallest = max(heights)
        edges = [_box_edges(b) for b in self.boxes if b.height >= tallest - 1e-9]
        return np.concatenate(edges).reshape(-1, 4) if edges else np.zeros((0, 4))

    def draw_only(self, wanted: np.ndarray | None) -> None:
        """Draw only the :attr:`static_bodies` marked in ``wanted`` (N,) bool (None: all); the
        others are made fully transparent, which TinyRenderer skips. Only bodies whose state
        changes are touched."""
        if wanted is None:
            if self._drawn.all():
                return
            wanted = np.ones_like(self._drawn)
        for k in np.flatnonzero(wanted != self._drawn):
            colour = self.static_colours[k] if wanted[k] else (0.0, 0.0, 0.0, 0.0)
            pb.changeVisualShape(self.static_bodies[k], -1, rgbaColor=colour,
                                 physicsClientId=self.client)
        self._drawn = np.array(wanted, dtype=bool)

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
