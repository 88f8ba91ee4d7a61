"""Sensors in a pybullet world: a planar laser and a pinhole camera, both on the car.

Robot frame: x forward, y left, z up, metres and radians. The laser (docs/reference.md, "Laser")
casts
``beams`` rays in a horizontal plane at ``height`` from its mount; a ray that hits nothing
returns ``max_range``. Two backends see the same geometry: ``analytic`` (default; a compiled
2-D cast against the world's footprint shapes, exact because every obstacle is taller than the
beam plane) and ``pybullet`` (rayTestBatch against the extruded 3-D world). Noise models (off
in ``reference`` mode): Gaussian range noise and dropout (a dropped beam returns
``max_range``, as a real scanner reports no return).
"""

from __future__ import annotations

import pkgutil
from dataclasses import dataclass

import numpy as np
import pybullet as pb

from neural_rmp.camera_views import camera_image_shape, view_yaws
from neural_rmp.geometry2d import beam_end_points, fan_angles
from neural_rmp.rmp.ackermann import CarState
from neural_rmp.sim.world.culling import ViewCuller, culls

RAY_BATCH = pb.MAX_RAY_INTERSECTION_BATCH_SIZE if hasattr(
    pb, "MAX_RAY_INTERSECTION_BATCH_SIZE") else 16384


@dataclass(frozen=True)
class LaserParams:
    """fov_min/fov_step in degrees; max_range, height, noise_std in m; dropout a probability."""

    beams: int = 50
    fov_min: float = -120.0
    fov_step: float = 4.8
    max_range: float = 50.0
    height: float = 0.2
    noise_std: float = 0.0
    dropout: float = 0.0
    backend: str = "analytic"  # analytic | pybullet

    def __post_init__(self) -> None:
        if self.backend not in ("analytic", "pybullet"):
            raise ValueError(f"laser backend must be analytic or pybullet, got {self.backend!r}")
        if self.beams < 1 or self.max_range <= 0 or not 0 <= self.dropout <= 1 or \
                self.noise_std < 0:
            raise ValueError(f"invalid laser parameters {self}")

    @property
    def angles(self) -> np.ndarray:
        """Beam angles in the robot frame, rad (default −120° … +115.2°)."""
        return fan_angles(self.fov_min, self.fov_step, 0, self.beams)

    def blind_sector_angles(self, count: int) -> np.ndarray:
        """``count`` bearings continuing the beams past the last one at the same spacing, rad,
        robot frame (default: 120°, 124.8°, …; 25 of them close the circle)."""
        return fan_angles(self.fov_min, self.fov_step, self.beams, count)

    def angles_with_blind_sector(self, count: int) -> np.ndarray:
        """The beams' bearings followed by ``count`` more continuing them through the blind
        sector (:meth:`blind_sector_angles`), rad, robot frame: what an expert with
        ``rear_sensing=map`` and ``rear_beams=count`` decides from."""
        return np.concatenate((self.angles, self.blind_sector_angles(count)))


class Laser:
    """Batched laser for many cars in one world."""

    def __init__(self, world, mount: tuple[float, float], params: LaserParams | None = None,
                 rng: np.random.Generator | None = None) -> None:
        self.world = world
        self.mount = np.asarray(mount, dtype=float)
        self.params = params or LaserParams()
        self.rng = rng or np.random.default_rng(0)
        self._cos = np.cos(self.params.angles)
        self._sin = np.sin(self.params.angles)

    def ranges(self, state: CarState) -> np.ndarray:
        """Ranges (B, beams) in m for B cars."""
        p = self.params
        theta = np.atleast_1d(state.theta)
        c, s = np.cos(theta)[:, None], np.sin(theta)[:, None]
        x = np.atleast_1d(state.x)[:, None] + c * self.mount[0] - s * self.mount[1]
        y = np.atleast_1d(state.y)[:, None] + s * self.mount[0] + c * self.mount[1]
        if p.backend == "analytic":
            origins = np.concatenate((x, y), axis=1)
            ranges = self.world.raycaster.cast(origins, theta[:, None] + self.params.angles,
                                               p.max_range)
        else:
            ranges = self._pybullet_ranges(x, y, c, s)
        if p.noise_std > 0:
            ranges = np.clip(ranges + self.rng.normal(0, p.noise_std, ranges.shape), 0,
                             p.max_range)
        if p.dropout > 0:
            ranges = np.where(self.rng.random(ranges.shape) < p.dropout, p.max_range, ranges)
        return ranges

    def _pybullet_ranges(self, x, y, c, s) -> np.ndarray:
        p = self.params
        dx = c * self._cos - s * self._sin  # world beam directions
        dy = s * self._cos + c * self._sin
        x, y = np.broadcast_arrays(x, y, dx)[:2]
        starts = np.stack((x, y, np.full(dx.shape, p.height)), -1).reshape(-1, 3)
        ends = np.stack((x + dx * p.max_range, y + dy * p.max_range,
                         np.full(dx.shape, p.height)), -1).reshape(-1, 3)
        fractions = np.empty(len(starts))
        for k in range(0, len(starts), RAY_BATCH):
            hits = pb.rayTestBatch(starts[k:k + RAY_BATCH].tolist(), ends[k:k + RAY_BATCH].tolist(),
                                   physicsClientId=self.world.client)
            fractions[k:k + len(hits)] = [h[2] if h[0] >= 0 else 1.0 for h in hits]
        return fractions.reshape(dx.shape) * p.max_range

    def points(self, ranges: np.ndarray) -> np.ndarray:
        """Beam end points (B, beams, 2) in the robot frame, m (the obstacle RMP's input)."""
        return beam_end_points(ranges, self._cos, self._sin, self.mount)


@dataclass(frozen=True)
class CameraParams:
    """width/height in pixels (of each view); fov_horizontal/vertical in degrees; mount x, z
    and near/far in m; views: what the car's cameras look at (names of VIEW_YAWS or yaws in
    degrees), all from the same mount, side by side in one image (H, W · len(views), 3)."""

    width: int = 64
    height: int = 64
    fov_horizontal: float = 118.6
    fov_vertical: float = 106.9
    mount_x: float = 0.065
    mount_z: float = 0.228
    near: float = 0.02
    far: float = 30.0
    renderer: str = "tiny"  # tiny | egl (falls back to tiny when EGL does not load)
    views: tuple = ("front",)

    def __post_init__(self) -> None:
        if not (16 <= self.width <= 1024 and 16 <= self.height <= 1024):
            raise ValueError(f"camera size must be 16..1024 px, got {self.width}x{self.height}")
        object.__setattr__(self, "views", tuple(self.views))
        view_yaws(self.views)  # raises for an unknown view

    @property
    def yaws(self) -> tuple[float, ...]:
        """Each view's yaw about the mount, degrees."""
        return view_yaws(self.views)

    @property
    def image_shape(self) -> tuple[int, int, int]:
        """(H, W · views, 3) of the rendered image."""
        return camera_image_shape({"height": self.height, "width": self.width,
                                   "views": self.views})

    def project(self, points: np.ndarray, z: float | np.ndarray = 0.0) -> tuple[np.ndarray,
                                                                                np.ndarray]:
        """Pixel coordinates (..., 2) = (column, row) of robot-frame points (..., 2) m at height
        ``z`` m, and whether each lies in front of the camera (beyond ``near``). The pinhole
        of :class:`Camera`: at (mount_x, 0, mount_z) looking along x, the fields of view
        spanning the image width and height."""
        points = np.asarray(points, dtype=float)
        depth = points[..., 0] - self.mount_x
        ahead = depth > self.near
        d = np.where(ahead, depth, np.nan)
        tan_h = np.tan(np.deg2rad(self.fov_horizontal) / 2)
        tan_v = np.tan(np.deg2rad(self.fov_vertical) / 2)
        column = 0.5 * self.width * (1.0 - points[..., 1] / (d * tan_h))
        row = 0.5 * self.height * (1.0 + (self.mount_z - np.asarray(z, float)) / (d * tan_v))
        return np.stack((column, row), -1), ahead


class Camera:
    """Pinhole camera (one per view) at the car's mount; uint8 RGB images (H, W · views, 3)."""

    def __init__(self, world, params: CameraParams | None = None,
                 culling: str | None = None) -> None:
        """``culling``: draw per view only the bodies it can see
        (:mod:`neural_rmp.sim.world.culling`; the same images): auto (worlds of at least
        ``CULL_MIN_BODIES`` static bodies: SLAM and ROS maps) | on | merged | off; None: the
        world's own setting."""
        self.world = world
        self.client = client = world.client
        self.params = params or CameraParams()
        p = self.params
        aspect = np.tan(np.deg2rad(p.fov_horizontal) / 2) / np.tan(np.deg2rad(p.fov_vertical) / 2)
        self._projection = pb.computeProjectionMatrixFOV(p.fov_vertical, float(aspect), p.near,
                                                         p.far, physicsClientId=client)
        self.light_direction = list(world.look.light_direction)
        self.renderer_name = "tiny"
        self._renderer = pb.ER_TINY_RENDERER
        if p.renderer == "egl" and self._load_egl():
            self.renderer_name = "egl"
            self._renderer = pb.ER_BULLET_HARDWARE_OPENGL
        self.culler = None  # TinyRenderer skips transparent bodies; EGL would draw them
        culling = getattr(world, "culling", "off") if culling is None else culling
        if culls(culling, len(world.static_bodies)) and self.renderer_name == "tiny":
            self.culler = ViewCuller(world.static_bounds(), world.occluder_faces(),
                                     p.fov_horizontal, p.width, p.near, p.far)

    def _load_egl(self) -> bool:
        egl = pkgutil.get_loader("eglRenderer")
        if egl is None:
            return False
        try:
            return pb.loadPlugin(egl.get_filename(), "_eglRendererPlugin",
                                 physicsClientId=self.client) >= 0
        except pb.error:
            return False

    def render(self, x: float, y: float, theta: float,
               light: Lighting | None = None) -> np.ndarray:
        """The image (H, W · views, 3) seen by a car at world pose (x, y, θ), lit by ``light``
        (None: the space's own light): each view side by side, in the order of ``views``."""
        p = self.params
        c, s = np.cos(theta), np.sin(theta)
        eye = [x + c * p.mount_x, y + s * p.mount_x, p.mount_z]
        views = [self._render_view(eye, theta + np.deg2rad(yaw), light) for yaw in p.yaws]
        return views[0] if len(views) == 1 else np.concatenate(views, axis=1)

    def _render_view(self, eye: list[float], heading: float,
                     light: Lighting | None) -> np.ndarray:
        """One view (H, W, 3) from world point ``eye`` looking along world ``heading`` rad."""
        p = self.params
        c, s = np.cos(heading), np.sin(heading)
        target = [eye[0] + c, eye[1] + s, p.mount_z]
        view = pb.computeViewMatrix(eye, target, [0, 0, 1], physicsClientId=self.client)
        self.world.draw_only(None if self.culler is None else self.culler.visible(eye, heading))
        extra = {} if light is None else light.pybullet_args()
        if light is None:
            extra["lightDirection"] = self.light_direction
        _, _, rgba, _, _ = pb.getCameraImage(
            p.width, p.height, view, self._projection, renderer=self._renderer, shadow=0,
            physicsClientId=self.client, **extra)
        return np.asarray(rgba, dtype=np.uint8).reshape(p.height, p.width, 4)[..., :3].copy()

    def render_batch(self, state: CarState,
                     lights: list[Lighting] | None = None) -> np.ndarray:
        """Images (B, H, W · views, 3) for B cars (rendering is per car); ``lights`` one per
        car."""
        xs, ys, ts = (np.atleast_1d(v) for v in (state.x, state.y, state.theta))
        per_car = lights if lights is not None else [None] * len(xs)
        return np.stack([self.render(float(a), float(b), float(t), light) for a, b, t, light in
                         zip(xs, ys, ts, per_car, strict=True)])


@dataclass(frozen=True)
class Lighting:
    """One light for the TinyRenderer: direction (world frame, towards the light), colour RGB in
    [0, 1] and the ambient / diffuse / specular coefficients."""

    direction: tuple[float, float, float]
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    ambient: float = 0.6
    diffuse: float = 0.35
    specular: float = 0.05

    def pybullet_args(self) -> dict:
        return {"lightDirection": list(self.direction), "lightColor": list(self.color),
                "lightAmbientCoeff": self.ambient, "lightDiffuseCoeff": self.diffuse,
                "lightSpecularCoeff": self.specular}

    @classmethod
    def random(cls, rng: np.random.Generator, ambient: tuple[float, float] = (0.4, 0.8),
               diffuse: tuple[float, float] = (0.2, 0.6),
               tint: float = 0.15) -> Lighting:
        """A random light above the floor (lighting randomisation, docs/reference.md, "Data,
        labels, networks and training"): direction
        uniform over the upper hemisphere's upper part, coefficients uniform in their ranges,
        colour 1 − U(0, tint) per channel."""
        azimuth = rng.uniform(0.0, 2 * np.pi)
        elevation = rng.uniform(np.deg2rad(20.0), np.deg2rad(90.0))
        direction = (np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth),
                     np.sin(elevation))
        color = 1.0 - rng.uniform(0.0, tint, 3)
        return cls(tuple(float(v) for v in direction), tuple(float(v) for v in color),
                   float(rng.uniform(*ambient)), float(rng.uniform(*diffuse)), 0.05)
