"""The ROS 2 node's logic without ROS: the latest message of each topic, the controller's inputs
made from them, and the command it publishes, failing safe.

Each control tick (``tick(now)``, at the controller's rate) turns the newest camera frame(s),
odometry and path or goal — and the laser scan, for a controller with ``obstacle_rmps`` — into
``Controller.step`` inputs. A topic that has never arrived, or whose newest message is older
than its limit (``Ages``: camera frames are checked by the controller's own guard on their
stamps), gives the safe command (brake toward rest, steering held) with its reason, as every
other fault of the controller does; the tick never raises.
Times are seconds on one clock (the node's ROS clock; header stamps are on it too).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from neural_rmp.camera_views import camera_image_shape, camera_views
from neural_rmp.ros2.messages import (
    MessageError,
    image_rgb,
    odometry,
    path_points,
    path_waypoint,
    resize,
    scan_points,
    stamp_s,
    to_robot,
)
from neural_rmp.runtime.controller import MAX_OBSTACLE_POINTS, Command, Controller


@dataclass
class Latest:
    """A topic's newest value and when it was stamped (s)."""

    value: object = None
    stamp: float | None = None


@dataclass(frozen=True)
class Ages:
    """How old (s) the newest odometry, path or goal and laser scan may be at a tick."""

    odometry: float = 0.2
    waypoint: float = 5.0
    scan: float = 0.2


@dataclass
class NodeCore:
    """The controller fed from ROS messages. ``lookahead``: m along a path to the waypoint."""

    controller: Controller
    lookahead: float = 5.0
    ages: Ages = field(default_factory=Ages)
    images: list[Latest] = field(default_factory=list)
    odom: Latest = field(default_factory=Latest)
    target: Latest = field(default_factory=Latest)
    scan: Latest = field(default_factory=Latest)
    steering: float = 0.0  # rad: the last command, the measured steering of an Ackermann car
    faults: dict[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        views = camera_views(self.controller.camera)
        self.images = [Latest() for _ in views]
        h, w, _ = camera_image_shape(self.controller.camera)
        self.view_shape = (h, w // len(views))

    def on_image(self, view: int, msg) -> str | None:
        """Keep camera ``view``'s frame (resized to the network's view); the reason when the
        message cannot be read (the frame is then missing until the next good one)."""
        try:
            self.images[view] = Latest(resize(image_rgb(msg), *self.view_shape), stamp_s(msg))
        except MessageError as exc:
            self.images[view] = Latest()
            return self._fault(f"input: camera view {view}: {exc}")
        return None

    def on_odometry(self, msg) -> None:
        self.odom = Latest(odometry(msg), stamp_s(msg))

    def on_path(self, msg) -> None:
        points = path_points(msg)
        self.target = Latest(points if len(points) else None, stamp_s(msg))

    def on_scan(self, msg) -> None:
        """Keep the scan's returns as robot-frame points (the laser at the vehicle's mount)."""
        mount = self.controller.vehicle.laser_mount
        self.scan = Latest(scan_points(msg, mount, MAX_OBSTACLE_POINTS), stamp_s(msg))

    def on_goal(self, msg) -> None:
        self.target = Latest(np.array([msg.pose.position.x, msg.pose.position.y]), stamp_s(msg))

    def _fault(self, reason: str) -> str:
        kind = reason.split(":", 1)[0]
        self.faults[kind] = self.faults.get(kind, 0) + 1
        return reason

    def _missing(self, now: float) -> str | None:
        """Why the topics cannot drive this tick (one line), or None."""
        if self.odom.value is None:
            return "missing: no odometry yet"
        if now - self.odom.stamp > self.ages.odometry:
            return (f"stale: odometry {1e3 * (now - self.odom.stamp):.0f} ms old > "
                    f"{1e3 * self.ages.odometry:.0f} ms")
        if self.target.value is None:
            return "missing: no path or goal yet"
        if now - self.target.stamp > self.ages.waypoint:
            return (f"stale: the path or goal is {now - self.target.stamp:.1f} s old > "
                    f"{self.ages.waypoint:.1f} s")
        if self.controller.obstacle_rmps is not None:
            if self.scan.value is None:
                return "missing: no laser scan yet"
            if now - self.scan.stamp > self.ages.scan:
                return (f"stale: laser scan {1e3 * (now - self.scan.stamp):.0f} ms old > "
                        f"{1e3 * self.ages.scan:.0f} ms")
        absent = [k for k, image in enumerate(self.images) if image.value is None]
        if absent:
            return f"missing: no frame of camera view {absent[0]}"
        return None

    def tick(self, now: float) -> Command:
        """The command for the next control period (never raises)."""
        reason = self._missing(now)
        speed = float(self.odom.value[1]) if self.odom.value is not None else 0.0
        if reason is not None:
            self._fault(reason)
            command = Command(*self.controller.safe_command(speed, self.steering), reason)
        else:
            pose, speed, yaw_rate = self.odom.value
            target = self.target.value
            try:
                waypoint = (path_waypoint(target, pose, self.lookahead) if target.ndim == 2
                            else to_robot(target, pose))
            except (ValueError, IndexError) as exc:  # a degenerate path
                waypoint = np.array([np.nan, np.nan])
                self._fault(f"input: waypoint: {exc}")
            image = np.concatenate([im.value for im in self.images], axis=1)
            oldest = min(im.stamp for im in self.images)
            command = self.controller.step(image, speed, self.steering, yaw_rate, waypoint,
                                           image_time=oldest, obstacles=self.scan.value)
        self.steering = command.steering
        return command


def ackermann_message(types, command: Command, stamp: float, frame_id: str = "base_link"):
    """An ``ackermann_msgs/AckermannDriveStamped`` of ``command`` from a message-class
    namespace ``types`` with ``AckermannDriveStamped``, ``AckermannDrive``, ``Header`` and
    ``Time`` (rclpy's modules, or rosbags' typestore classes)."""
    sec = int(np.floor(stamp))
    header = types.Header(stamp=types.Time(sec=sec, nanosec=round((stamp - sec) * 1e9)),
                          frame_id=frame_id)
    drive = types.AckermannDrive(steering_angle=float(command.steering),
                                 steering_angle_velocity=0.0, speed=float(command.speed),
                                 acceleration=0.0, jerk=0.0)
    return types.AckermannDriveStamped(header=header, drive=drive)
