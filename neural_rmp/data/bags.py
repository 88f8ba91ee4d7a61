"""A real car's ROS bag → the log format (:mod:`neural_rmp.data.logs`) → expert-labelled shards.

    neural-rmp-logs import-bag BAG [BAG ...] --out data/finetune [--camera /cam/image_raw ...]
        [--scan /scan] [--odom /odom] [--drive /drive | --twist /cmd_vel] [--path /plan |
        --goal /goal_pose] [--tolerance 0.05] [overrides ...]

Reads ROS 2 bags (sqlite3 or MCAP storage) and ROS 1 bags with ``rosbags`` (no ROS install):

- cameras: ``sensor_msgs/Image`` (rgb8, bgr8, mono8) or ``sensor_msgs/CompressedImage`` (JPEG,
  PNG), resized to the training camera (``data.camera``); several ``--camera`` topics are the
  views of ``data.camera.views`` in that order, side by side in one image;
- laser: ``sensor_msgs/LaserScan`` of any beam count, angle range and direction, resampled to
  the configured laser: each configured beam takes the nearest range within half a configured
  step of its bearing (the shortest of them), and a bearing the scan does not cover, or a
  reading that is NaN, infinite or outside [range_min, range_max], reads as the laser's
  ``max_range`` (nothing seen there). The scan is taken in the robot frame (the laser's frame
  aligned with the car, at the vehicle config's mount);
- odometry: ``nav_msgs/Odometry``: speed (twist.linear.x), yaw rate (twist.angular.z), pose;
- steering: ``ackermann_msgs/AckermannDriveStamped`` (drive.steering_angle), or a
  ``geometry_msgs/Twist`` command through the car's kinematics (ψ = atan(L ω / v), held while
  |v| < 0.05 m/s);
- the waypoint: from a ``nav_msgs/Path`` the path point ``planner.lookahead`` m along it past
  the point nearest the car (as the planner chooses its local goal, without the visibility
  check a map would allow), or a goal ``geometry_msgs/PoseStamped``; in the robot frame.

Every frame of the first camera is a log frame: each sensor topic's (other cameras, laser,
odometry) message stamped within ``--tolerance`` s of the frame's, and the steering command and
path or goal in force (the latest at or before the frame); frames where a topic has none are
dropped and counted per topic. A bag without a required
topic is one error listing the topics it has; nothing is written then.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from neural_rmp.config import one_line
from neural_rmp.data.logs import LogError, import_log, write_log
from neural_rmp.ros2.messages import (
    MessageError,
    image_rgb,
    odometry,
    path_points,
    path_waypoint,
    resize,
    scan_ranges,
    stamp_s,
    to_robot,
    twist_steering,
    typestore,
)

IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
STILL = 0.05  # m/s below which a Twist command's steering is held


@dataclass(frozen=True)
class BagTopics:
    """The topics a drive is read from (None: not used)."""

    cameras: tuple[str, ...] = ("/camera/image_raw",)
    scan: str = "/scan"
    odom: str = "/odom"
    drive: str | None = "/drive"
    twist: str | None = None
    path: str | None = "/plan"
    goal: str | None = None
    tolerance: float = 0.05  # s between a frame's stamp and a message's


class Series:
    """One topic's messages in stamp order: (stamps s, values)."""

    def __init__(self) -> None:
        self.stamps: list[float] = []
        self.values: list = []

    def add(self, stamp: float, value) -> None:
        self.stamps.append(stamp)
        self.values.append(value)

    def at(self, t: float, tolerance: float | None):
        """The latest value stamped within ``tolerance`` s of ``t`` (the next one when none
        is at or before ``t``); with ``tolerance`` None the latest at or before ``t``, however
        old (a command or a path: the one in force). None when there is none."""
        if not self.stamps:
            return None
        stamps = np.asarray(self.stamps)
        k = int(np.searchsorted(stamps, t + 1e-9, side="right")) - 1
        if tolerance is None:
            return self.values[k] if k >= 0 else None
        options = [i for i in (k, k + 1) if 0 <= i < len(stamps)
                   and abs(stamps[i] - t) <= tolerance]
        return self.values[options[0]] if options else None


def read_bag(bag: Path, topics: BagTopics, cfg
             ) -> tuple[dict[str, np.ndarray], float, dict[str, int]]:
    """The log frames of a bag (the datasets of the log format), the seconds between them and
    the frames dropped per missing topic."""
    from rosbags.highlevel import AnyReader

    from neural_rmp.camera_views import camera_image_shape, camera_views
    from neural_rmp.sim.world.sensors import LaserParams

    laser = LaserParams(**cfg.laser)
    angles = laser.angles
    views = camera_views(cfg.data.camera)
    height, width, _ = camera_image_shape(cfg.data.camera)
    if len(topics.cameras) != len(views):
        raise LogError(f"{bag}: {len(topics.cameras)} camera topics for the "
                       f"{len(views)} views of data.camera.views {list(views)}")
    view_width = width // len(views)
    wheelbase = float(cfg.vehicle.wheelbase)
    lookahead = float(cfg.planner.lookahead)
    try:
        reader = AnyReader([Path(bag)], default_typestore=typestore())
        reader.open()
    except Exception as exc:  # rosbags' errors for a file that is not a bag
        raise LogError(f"{bag}: not a readable ROS bag ({one_line(exc)})") from None
    try:
        present = {c.topic: c.msgtype for c in reader.connections}
        steering_topic = topics.drive if topics.drive in present else topics.twist
        waypoint_topic = topics.path if topics.path in present else topics.goal
        wanted = {**{t: "camera" for t in topics.cameras}, topics.scan: "scan",
                  topics.odom: "odometry"}
        missing = [t for t in wanted if t not in present]
        if steering_topic not in present:
            missing.append(f"{topics.drive or topics.twist} (steering)")
        if waypoint_topic not in present:
            missing.append(f"{topics.path or topics.goal} (waypoint)")
        if missing:
            listed = ", ".join(f"{t} [{m.split('/')[-1]}]" for t, m in sorted(present.items()))
            raise LogError(f"{bag}: no {', '.join(missing)} topic; the bag has: {listed}")
        series = {t: Series() for t in (*topics.cameras, topics.scan, topics.odom,
                                         steering_topic, waypoint_topic)}
        connections = [c for c in reader.connections if c.topic in series]
        for connection, bag_time, raw in reader.messages(connections=connections):
            topic, msgtype = connection.topic, connection.msgtype
            where = f"{bag}: {topic} at {bag_time * 1e-9:.3f} s"
            try:
                msg = reader.deserialize(raw, msgtype)
            except Exception as exc:
                raise LogError(f"{where}: a message that cannot be read ({one_line(exc)})"
                               ) from None
            stamp = stamp_s(msg) if hasattr(msg, "header") else bag_time * 1e-9
            try:
                value = _value(topic, msgtype, msg, topics, steering_topic, angles,
                               laser.max_range, (height, view_width), wheelbase)
            except MessageError as exc:
                raise LogError(f"{where}: {exc}") from None
            if value is not None:
                series[topic].add(stamp, value)
    finally:
        reader.close()
    return _align(series, topics, steering_topic, waypoint_topic, lookahead)


def _value(topic: str, msgtype: str, msg, topics: BagTopics, steering_topic: str,
           angles: np.ndarray, max_range: float, view: tuple[int, int], wheelbase: float):
    """What a log frame takes from one message of ``topic`` (None: nothing)."""
    if topic in topics.cameras:
        if msgtype not in IMAGE_TYPES:
            raise MessageError(f"a {msgtype}, not an image")
        return resize(image_rgb(msg), *view)
    if topic == topics.scan:
        return scan_ranges(msg, angles, max_range)
    if topic == topics.odom:
        return odometry(msg)
    if topic == steering_topic:
        if msgtype.endswith("AckermannDriveStamped"):
            return float(msg.drive.steering_angle)
        twist = getattr(msg, "twist", msg)  # Twist or TwistStamped
        steer = twist_steering(float(twist.linear.x), float(twist.angular.z), wheelbase, STILL)
        return math.nan if steer is None else steer  # NaN: standing still, steering held
    if msgtype.endswith("Path"):
        points = path_points(msg)
        return points if len(points) else None
    return np.array([msg.pose.position.x, msg.pose.position.y])


def _align(series: dict[str, Series], topics: BagTopics, steering_topic: str,
           waypoint_topic: str, lookahead: float
           ) -> tuple[dict[str, np.ndarray], float, dict[str, int]]:
    """Log frames at the first camera's frames: (datasets, dt s, frames dropped per topic)."""
    camera = topics.cameras[0]
    frames: dict[str, list] = {k: [] for k in ("images", "scan", "speed", "steering",
                                               "yaw_rate", "waypoint", "pose")}
    stamps: list[float] = []
    dropped: dict[str, int] = {}
    held_steering = 0.0
    tol = topics.tolerance
    for t, image in zip(series[camera].stamps, series[camera].values, strict=True):
        got = {topic: s.at(t, None if topic in (steering_topic, waypoint_topic) else tol)
               for topic, s in series.items() if topic != camera}
        gaps = [topic for topic, value in got.items() if value is None]
        if gaps:
            for topic in gaps:
                dropped[topic] = dropped.get(topic, 0) + 1
            continue
        pose, speed, yaw_rate = got[topics.odom]
        steering = got[steering_topic]
        held_steering = held_steering if math.isnan(steering) else steering
        target = got[waypoint_topic]
        waypoint = (path_waypoint(target, pose, lookahead) if target.ndim == 2
                    else to_robot(target, pose))
        frames["images"].append(np.concatenate([image, *(got[c] for c in topics.cameras[1:])],
                                               axis=1))
        frames["scan"].append(got[topics.scan])
        frames["speed"].append(speed)
        frames["steering"].append(held_steering)
        frames["yaw_rate"].append(yaw_rate)
        frames["waypoint"].append(waypoint)
        frames["pose"].append(pose)
        stamps.append(t)
    if len(stamps) < 2:
        raise LogError(f"{len(stamps)} frames had every topic within {tol} s of the camera's "
                       f"(dropped per topic: {dropped or 'none'})")
    out = {"images": np.stack(frames["images"]).astype(np.uint8),
           "scan": np.asarray(frames["scan"], np.float32),
           **{k: np.asarray(frames[k], np.float64) for k in ("speed", "steering", "yaw_rate",
                                                              "waypoint", "pose")}}
    return out, float(np.median(np.diff(stamps))), dropped


def import_bag(bag: str | Path, cfg, out_dir: str | Path, topics: BagTopics = BagTopics()
               ) -> tuple[Path, dict[str, int]]:
    """A bag's drive written as a log ``out_dir/logs/BAG.h5`` and imported as a shard of
    ``out_dir`` (with the configured expert's labels); (the log, frames dropped per topic).
    Nothing is written when the bag cannot be read."""
    from neural_rmp.sim.world.sensors import LaserParams

    bag = Path(bag)
    if not bag.exists():
        raise LogError(f"{bag}: bag does not exist")
    try:
        frames, dt, dropped = read_bag(bag, topics, cfg)
    except LogError as exc:
        message = str(exc)
        raise LogError(message if message.startswith(str(bag)) else f"{bag}: {message}"
                       ) from None
    out_dir = Path(out_dir)
    log = out_dir / "logs" / f"{bag.stem}.h5"
    log.parent.mkdir(parents=True, exist_ok=True)
    write_log(log, frames, LaserParams(**cfg.laser).angles, tuple(cfg.vehicle.laser_mount), dt)
    import_log(log, cfg, out_dir)
    return log, dropped


def main(argv: Sequence[str] | None = None) -> int:
    """``neural-rmp-logs``: ``import-bag`` here, ``import`` and ``record`` in data.logs."""
    from neural_rmp.data import logs

    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] in (["-h"], ["--help"]):
        print("neural-rmp-logs import-bag BAG [BAG ...] --out DIR [topics] [overrides]: a ROS "
              "bag of a real drive → a log → expert-labelled shards (import-bag --help)\n")
    if not argv or argv[0] != "import-bag":
        return logs.main(argv)
    parser = argparse.ArgumentParser(prog="neural-rmp-logs import-bag",
                                     description="a ROS bag of a real drive → expert-labelled "
                                                 "shards (via the log format)")
    parser.add_argument("bags", nargs="+", type=Path)
    parser.add_argument("--out", type=Path, required=True, help="shard directory")
    parser.add_argument("--camera", action="append", default=None,
                        help="image topic, once per view (default /camera/image_raw)")
    parser.add_argument("--scan", default="/scan")
    parser.add_argument("--odom", default="/odom")
    parser.add_argument("--drive", default="/drive", help="AckermannDriveStamped topic")
    parser.add_argument("--twist", default=None, help="Twist command topic, when no --drive")
    parser.add_argument("--path", default="/plan", help="nav_msgs/Path topic")
    parser.add_argument("--goal", default=None, help="goal PoseStamped topic, when no --path")
    parser.add_argument("--tolerance", type=float, default=0.05, help="s")
    parser.add_argument("overrides", nargs="*", default=[], help="Hydra overrides (train config)")
    args = parser.parse_args(argv[1:])
    topics = BagTopics(tuple(args.camera or ("/camera/image_raw",)), args.scan, args.odom,
                       args.drive, args.twist, args.path, args.goal, args.tolerance)

    def run(cfg) -> None:
        for bag in args.bags:
            log, dropped = import_bag(bag, cfg, args.out, topics)
            print(f"{bag}: log {log}; frames dropped per topic: {dropped or 'none'}")
        print(f"shards and manifest: {args.out / 'manifest.json'}")

    return logs.with_train_config(args.overrides, run)


if __name__ == "__main__":
    sys.exit(main())
