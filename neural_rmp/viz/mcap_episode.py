"""An evaluated episode as a ROS 2 bag in MCAP storage, for Foxglove and ``ros2 bag play``.

Standard messages only, stamped in simulated time (the episode starts at 1 s): the map
(``/map``, ``nav_msgs/OccupancyGrid``, once), the car's pose as TF (``/tf``: map → base_link,
and base_link → laser, camera at their mounts on ``/tf_static``) and odometry (``/odom``), the
laser (``/scan``, ``sensor_msgs/LaserScan``), the camera (``/camera/image/compressed``, JPEG),
the planned path (``/plan``, ``nav_msgs/Path``, once) and the waypoint (``/waypoint``,
``geometry_msgs/PointStamped`` in base_link), the command (``/drive``,
``ackermann_msgs/AckermannDriveStamped``: ``acceleration`` v̇ m/s², ``steering_angle_velocity``
ψ̇ rad/s, with the speed and steering angle of the step) and the RMPs per control point
(``/rmp/expert`` and ``/rmp/predicted``, ``visualization_msgs/MarkerArray`` in base_link: an
arrow from the point along its acceleration, 0.25 s² long, and an ellipse of its metric,
axes ∝ √eigenvalue, the largest 0.1 m across). Written with ``rosbags`` (no ROS install).
"""

from __future__ import annotations

import dataclasses
import math
import os
import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from neural_rmp.ros2.messages import typestore
from neural_rmp.viz.film import FilmFrame

START = 1.0            # s: simulated time of the first step
ARROW_SECONDS2 = 0.25  # s²: an acceleration arrow's length per m/s²
ELLIPSE_SIZE = 0.1     # m: the largest metric ellipse's major axis
TOPICS = {
    "/map": "nav_msgs/msg/OccupancyGrid", "/tf": "tf2_msgs/msg/TFMessage",
    "/tf_static": "tf2_msgs/msg/TFMessage", "/odom": "nav_msgs/msg/Odometry",
    "/scan": "sensor_msgs/msg/LaserScan", "/camera/image/compressed":
    "sensor_msgs/msg/CompressedImage", "/plan": "nav_msgs/msg/Path",
    "/waypoint": "geometry_msgs/msg/PointStamped",
    "/drive": "ackermann_msgs/msg/AckermannDriveStamped",
    "/rmp/expert": "visualization_msgs/msg/MarkerArray",
    "/rmp/predicted": "visualization_msgs/msg/MarkerArray",
}
COLOURS = {"expert": (0.84, 0.15, 0.16), "predicted": (0.12, 0.47, 0.71)}


class Messages:
    """Builds rosbags message objects, filling every field not given with its zero value."""

    def __init__(self) -> None:
        self.store = typestore()

    def __call__(self, name: str, **given):
        cls = self.store.types[name]
        values = {}
        for f in dataclasses.fields(cls):
            if f.name in given:
                values[f.name] = given[f.name]
            elif not str(f.type).startswith("ClassVar"):
                values[f.name] = self._zero(str(f.type))
        return cls(**values)

    def _zero(self, kind: str):
        if kind in ("str",):
            return ""
        if kind in ("int",):
            return 0
        if kind in ("float",):
            return 0.0
        if kind in ("bool",):
            return False
        if kind.startswith("list["):
            return []
        if kind.startswith("np.ndarray"):
            dtype = kind.rsplit("np.", 1)[-1].rstrip("]")
            return np.zeros(0, dtype=dtype)
        return self(kind.replace("__msg__", "/msg/").replace("__", "/"))

    def time(self, t: float):
        sec = math.floor(t)
        return self("builtin_interfaces/msg/Time", sec=sec, nanosec=round((t - sec) * 1e9))

    def header(self, t: float, frame: str):
        return self("std_msgs/msg/Header", stamp=self.time(t), frame_id=frame)

    def quaternion(self, yaw: float):
        return self("geometry_msgs/msg/Quaternion", x=0.0, y=0.0, z=math.sin(yaw / 2),
                    w=math.cos(yaw / 2))

    def point(self, x: float, y: float, z: float = 0.0):
        return self("geometry_msgs/msg/Point", x=float(x), y=float(y), z=float(z))

    def pose(self, x: float, y: float, yaw: float):
        return self("geometry_msgs/msg/Pose", position=self.point(x, y),
                    orientation=self.quaternion(yaw))

    def transform(self, t: float, parent: str, child: str, x: float, y: float, yaw: float,
                  z: float = 0.0):
        return self("geometry_msgs/msg/TransformStamped", header=self.header(t, parent),
                    child_frame_id=child, transform=self(
                        "geometry_msgs/msg/Transform",
                        translation=self("geometry_msgs/msg/Vector3", x=float(x), y=float(y),
                                         z=float(z)),
                        rotation=self.quaternion(yaw)))


def occupancy_grid(m: Messages, floorplan, t: float):
    """The floorplan as an OccupancyGrid (its grid is already 0 free, 100 occupied, −1
    unknown, row 0 at the origin)."""
    grid = np.asarray(floorplan.grid, dtype=np.int8)
    x, y, yaw = floorplan.origin
    info = m("nav_msgs/msg/MapMetaData", map_load_time=m.time(t),
             resolution=float(floorplan.resolution), width=int(grid.shape[1]),
             height=int(grid.shape[0]), origin=m.pose(x, y, yaw))
    return m("nav_msgs/msg/OccupancyGrid", header=m.header(t, "map"), info=info,
             data=np.ascontiguousarray(grid).reshape(-1))


def rmp_markers(m: Messages, t: float, points: np.ndarray,
                rmp: tuple[np.ndarray, np.ndarray] | None, kind: str, dt: float):
    """Arrows (accelerations) and ellipses (metrics) of per-point RMPs, robot frame; an
    empty array deletes the kind's markers."""
    if rmp is None:
        return m("visualization_msgs/msg/MarkerArray", markers=[m(
            "visualization_msgs/msg/Marker", header=m.header(t, "base_link"), ns=kind,
            action=3, pose=m.pose(0, 0, 0))])  # DELETEALL
    accel, metric = rmp
    r, g, b = COLOURS[kind]
    colour = m("std_msgs/msg/ColorRGBA", r=r, g=g, b=b, a=0.9)
    life = m("builtin_interfaces/msg/Duration", sec=0, nanosec=round(1.5 * dt * 1e9))
    eig, vec = np.linalg.eigh(0.5 * (metric + np.swapaxes(metric, -1, -2)))
    eig = np.clip(eig, 0.0, None)
    scale = ELLIPSE_SIZE / 2 / max(math.sqrt(float(eig.max(initial=0.0))), 1e-12)
    markers = []
    for k, (p, a) in enumerate(zip(points, accel, strict=True)):
        end = p + ARROW_SECONDS2 * a
        markers.append(m("visualization_msgs/msg/Marker", header=m.header(t, "base_link"),
                         ns=f"{kind}/accel", id=k, type=0, action=0, pose=m.pose(0, 0, 0),
                         scale=m("geometry_msgs/msg/Vector3", x=0.008, y=0.016, z=0.02),
                         color=colour, lifetime=life,
                         points=[m.point(*p, 0.05), m.point(*end, 0.05)]))
        major = vec[k][:, 1]
        markers.append(m("visualization_msgs/msg/Marker", header=m.header(t, "base_link"),
                         ns=f"{kind}/metric", id=k, type=3, action=0,
                         pose=m("geometry_msgs/msg/Pose", position=m.point(*p, 0.04),
                                orientation=m.quaternion(math.atan2(major[1], major[0]))),
                         scale=m("geometry_msgs/msg/Vector3",
                                 x=max(2 * scale * math.sqrt(eig[k, 1]), 1e-3),
                                 y=max(2 * scale * math.sqrt(eig[k, 0]), 1e-3), z=0.004),
                         color=m("std_msgs/msg/ColorRGBA", r=r, g=g, b=b, a=0.35),
                         lifetime=life))
    return m("visualization_msgs/msg/MarkerArray", markers=markers)


def write_episode_mcap(path: str | Path, frames: Sequence[FilmFrame], floorplan,
                       planned: np.ndarray, dt: float, laser_angles: np.ndarray,
                       max_range: float, laser_mount, camera_mount, points: np.ndarray,
                       jpeg_quality: int = 90) -> Path:
    """One episode's frames as a rosbag2 directory ``path`` (metadata.yaml and one .mcap file;
    written beside and renamed into place). ``planned`` (N, 2) m world frame; the laser's
    bearings (rad, robot frame, evenly spaced) and range (m); mounts (x, y) m on the car;
    ``points`` (P, 2): the control points, robot frame."""
    import cv2
    from rosbags.rosbag2 import StoragePlugin, Writer

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    m = Messages()
    angles = np.asarray(laser_angles, float)
    step = float(np.mean(np.diff(angles))) if len(angles) > 1 else 0.0
    scratch = Path(tempfile.mkdtemp(prefix=f".{path.name}.", dir=path.parent))
    tmp = scratch / path.name  # the bag directory, made by the writer
    try:
        with Writer(tmp, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
            conns = {topic: writer.add_connection(topic, kind, typestore=m.store)
                     for topic, kind in TOPICS.items()}

            def put(topic: str, t: float, msg) -> None:
                writer.write(conns[topic], round(t * 1e9),
                             m.store.serialize_cdr(msg, TOPICS[topic]))

            put("/map", START, occupancy_grid(m, floorplan, START))
            put("/tf_static", START, m("tf2_msgs/msg/TFMessage", transforms=[
                m.transform(START, "base_link", "laser", *laser_mount, 0.0),
                m.transform(START, "base_link", "camera", *camera_mount, 0.0, z=0.1)]))
            put("/plan", START, m("nav_msgs/msg/Path", header=m.header(START, "map"), poses=[
                m("geometry_msgs/msg/PoseStamped", header=m.header(START, "map"),
                  pose=m.pose(x, y, 0.0)) for x, y in np.asarray(planned, float)]))
            for i, f in enumerate(frames):
                t = START + i * dt
                x, y, yaw = (float(v) for v in f.pose)
                put("/tf", t, m("tf2_msgs/msg/TFMessage",
                                transforms=[m.transform(t, "map", "base_link", x, y, yaw)]))
                twist = m("geometry_msgs/msg/Twist",
                          linear=m("geometry_msgs/msg/Vector3", x=f.speed, y=0.0, z=0.0),
                          angular=m("geometry_msgs/msg/Vector3", x=0.0, y=0.0, z=f.yaw_rate))
                put("/odom", t, m("nav_msgs/msg/Odometry", header=m.header(t, "map"),
                                  child_frame_id="base_link",
                                  pose=m("geometry_msgs/msg/PoseWithCovariance",
                                         pose=m.pose(x, y, yaw), covariance=np.zeros(36)),
                                  twist=m("geometry_msgs/msg/TwistWithCovariance",
                                          twist=twist, covariance=np.zeros(36))))
                if f.ranges is not None:
                    put("/scan", t, m("sensor_msgs/msg/LaserScan", header=m.header(t, "laser"),
                                      angle_min=float(angles[0]), angle_max=float(angles[-1]),
                                      angle_increment=step, scan_time=float(dt),
                                      range_min=0.0, range_max=float(max_range),
                                      ranges=np.asarray(f.ranges, np.float32)))
                ok, jpeg = cv2.imencode(".jpg", np.ascontiguousarray(f.image[..., ::-1]),
                                        [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
                if ok:
                    put("/camera/image/compressed", t, m(
                        "sensor_msgs/msg/CompressedImage", header=m.header(t, "camera"),
                        format="jpeg", data=jpeg.reshape(-1)))
                put("/waypoint", t, m("geometry_msgs/msg/PointStamped",
                                      header=m.header(t, "base_link"),
                                      point=m.point(*f.waypoint)))
                put("/drive", t, m("ackermann_msgs/msg/AckermannDriveStamped",
                                   header=m.header(t, "base_link"), drive=m(
                                       "ackermann_msgs/msg/AckermannDrive",
                                       steering_angle=float(f.steering),
                                       steering_angle_velocity=float(f.controls[1]),
                                       speed=float(f.speed),
                                       acceleration=float(f.controls[0]))))
                put("/rmp/expert", t, rmp_markers(m, t, points, f.expert, "expert", dt))
                put("/rmp/predicted", t, rmp_markers(m, t, points, f.predicted, "predicted",
                                                     dt))
        if path.exists():
            shutil.rmtree(path)
        os.replace(tmp, path)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return path
