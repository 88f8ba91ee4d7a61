"""ROS message fields ↔ the arrays the controller and the log format use (robot frame: x forward,
y left, m, rad). Works on rclpy's messages and rosbags' alike (the same field names). Runs on
Python >= 3.8; OpenCV is imported only to decode a compressed image."""

from __future__ import annotations

import math

import numpy as np

ACKERMANN_MSGS = {
    "ackermann_msgs/msg/AckermannDrive": (
        "float32 steering_angle\nfloat32 steering_angle_velocity\nfloat32 speed\n"
        "float32 acceleration\nfloat32 jerk\n"),
    "ackermann_msgs/msg/AckermannDriveStamped": (
        "std_msgs/Header header\nackermann_msgs/AckermannDrive drive\n"),
}


def typestore():
    """rosbags' message classes: ROS 2 Humble's standard messages plus ackermann_msgs (needs
    the ``rosbags`` package)."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    types = {}
    for name, text in ACKERMANN_MSGS.items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


class MessageError(ValueError):
    """A message whose contents cannot be used; the text says which field."""


def stamp_s(msg) -> float:
    """A stamped message's header time, s."""
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def image_rgb(msg) -> np.ndarray:
    """RGB uint8 (H, W, 3) of a ``sensor_msgs/Image`` (rgb8, bgr8, mono8) or
    ``sensor_msgs/CompressedImage`` (JPEG, PNG; needs OpenCV)."""
    data = np.frombuffer(bytes(msg.data), dtype=np.uint8) if not isinstance(
        msg.data, np.ndarray) else msg.data.astype(np.uint8, copy=False)
    if hasattr(msg, "format"):
        import cv2

        pixels = cv2.imdecode(data, cv2.IMREAD_COLOR)
        if pixels is None:
            raise MessageError(f"a {msg.format or 'compressed'} image that cannot be decoded")
        return np.ascontiguousarray(pixels[..., ::-1])
    channels = {"rgb8": 3, "bgr8": 3, "mono8": 1}.get(msg.encoding)
    if channels is None:
        raise MessageError(f"image encoding {msg.encoding!r} (rgb8, bgr8 or mono8 are read)")
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    if h * step != data.size or step < w * channels:
        raise MessageError(f"image data of {data.size} bytes for {h} x {w} {msg.encoding} "
                           f"(step {step})")
    pixels = data.reshape(h, step)[:, :w * channels].reshape(h, w, channels)
    if msg.encoding == "mono8":
        return np.repeat(pixels, 3, axis=2)
    return np.ascontiguousarray(pixels[..., ::-1] if msg.encoding == "bgr8" else pixels)


def resize(image: np.ndarray, height: int, width: int) -> np.ndarray:
    """``image`` (H, W, 3) at (height, width): OpenCV's area interpolation where installed,
    else the nearest pixel."""
    if image.shape[:2] == (height, width):
        return image
    try:
        import cv2
    except ImportError:
        rows = (np.arange(height) * image.shape[0] // height).astype(int)
        cols = (np.arange(width) * image.shape[1] // width).astype(int)
        return np.ascontiguousarray(image[rows][:, cols])
    return cv2.resize(image, (width, height), interpolation=cv2.INTER_AREA)


def scan_ranges(msg, angles: np.ndarray, max_range: float) -> np.ndarray:
    """A ``sensor_msgs/LaserScan`` at ``angles`` (rad, robot frame; the scan's frame taken as
    the robot's): for each bearing the shortest valid reading within half the bearings' step
    of it; ``max_range`` where there is none (NaN, infinite and out-of-[range_min, range_max]
    readings are not valid). Any beam count, angle range and direction."""
    ranges = np.asarray(msg.ranges, dtype=float)
    bearings = msg.angle_min + msg.angle_increment * np.arange(len(ranges))
    valid = np.isfinite(ranges) & (ranges >= msg.range_min) & (ranges <= msg.range_max)
    bearings, ranges = bearings[valid], ranges[valid]
    angles = np.asarray(angles, dtype=float)
    step = float(np.median(np.abs(np.diff(angles)))) if len(angles) > 1 else math.pi
    out = np.full(len(angles), float(max_range))
    if not len(ranges):
        return out
    offset = np.angle(np.exp(1j * (bearings[None, :] - angles[:, None])))  # (beams, readings)
    candidates = np.where(np.abs(offset) <= step / 2 + 1e-9, ranges[None, :], np.inf)
    shortest = candidates.min(axis=1)
    return np.where(np.isfinite(shortest), np.minimum(shortest, max_range), out)


def scan_points(msg, mount, limit: int) -> np.ndarray:
    """A ``sensor_msgs/LaserScan``'s valid readings as points (N, 2) m in the robot frame (the
    scan's frame taken as the robot's, its origin at the laser ``mount`` (x, y) m): NaN,
    infinite and out-of-[range_min, range_max] readings dropped; of a scan with more than
    ``limit`` beams every k-th beam, k the least that keeps at most ``limit``."""
    ranges = np.asarray(msg.ranges, dtype=float)
    bearings = msg.angle_min + msg.angle_increment * np.arange(len(ranges))
    keep = max(1, -(-len(ranges) // int(limit)))
    ranges, bearings = ranges[::keep], bearings[::keep]
    valid = np.isfinite(ranges) & (ranges >= msg.range_min) & (ranges <= msg.range_max)
    ranges, bearings = ranges[valid], bearings[valid]
    mx, my = (float(v) for v in mount)
    return np.stack((mx + ranges * np.cos(bearings), my + ranges * np.sin(bearings)), -1)


def yaw_of(q) -> float:
    """The yaw (rad) of a ``geometry_msgs/Quaternion``."""
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


def odometry(msg) -> tuple[np.ndarray, float, float]:
    """(pose (x, y, θ) m, rad; speed m/s; yaw rate rad/s) of a ``nav_msgs/Odometry``."""
    p, v = msg.pose.pose, msg.twist.twist
    return (np.array([p.position.x, p.position.y, yaw_of(p.orientation)]), float(v.linear.x),
            float(v.angular.z))


def to_robot(point, pose: np.ndarray) -> np.ndarray:
    """A world point (x, y) in the robot frame of ``pose`` (x, y, θ)."""
    dx, dy = point[0] - pose[0], point[1] - pose[1]
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.array([c * dx + s * dy, -s * dx + c * dy])


def path_points(msg) -> np.ndarray:
    """The (N, 2) positions of a ``nav_msgs/Path``."""
    return np.array([[s.pose.position.x, s.pose.position.y] for s in msg.poses],
                    dtype=float).reshape(-1, 2)


def path_waypoint(path: np.ndarray, pose: np.ndarray, lookahead: float) -> np.ndarray:
    """The point ``lookahead`` m along ``path`` past its point nearest the car, robot frame."""
    start = int(np.argmin(np.hypot(*(path - pose[:2]).T)))
    rest = path[start:]
    along = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(rest, axis=0).T))))
    k = int(np.searchsorted(along, lookahead, side="right")) - 1
    return to_robot(rest[min(k, len(rest) - 1)], pose)


def twist_steering(speed: float, yaw_rate: float, wheelbase: float,
                   still: float = 0.05) -> float | None:
    """The steering angle (rad) a ``Twist`` command implies through the kinematics
    (ψ = atan(L ω / v)); None below ``still`` m/s, where it implies none."""
    if abs(speed) < still:
        return None
    return math.atan(wheelbase * yaw_rate / speed)
