"""The ROS 2 node's ROS-free core, fed with rosbags' message classes: messages become the
controller's inputs, its command an AckermannDriveStamped, and missing or stale topics the safe
command with their reason."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from neural_rmp.ros2.core import Ages, NodeCore, ackermann_message
from neural_rmp.ros2.messages import image_rgb, resize
from neural_rmp.runtime.controller import Controller, Guard
from tests.test_bags import STORE, jpeg_image, msg, odometry, pose_stamped, raw_image, straight_path

TYPES = SimpleNamespace(
    AckermannDriveStamped=STORE.types["ackermann_msgs/msg/AckermannDriveStamped"],
    AckermannDrive=STORE.types["ackermann_msgs/msg/AckermannDrive"],
    Header=STORE.types["std_msgs/msg/Header"], Time=STORE.types["builtin_interfaces/msg/Time"])


def core(exported, now: float, **ages) -> NodeCore:
    controller = Controller.from_file(exported, rate_hz=10.0, guard=Guard(deadline=5.0))
    controller.clock = lambda: now
    return NodeCore(controller, lookahead=2.0, ages=Ages(**ages))


def test_messages_become_the_controllers_inputs_and_its_command_a_drive_message(exported):
    t = 10.0
    node = core(exported, t)
    assert node.on_image(0, raw_image(t - 0.05)) is None
    node.on_odometry(odometry(t - 0.02))  # at x = 0.5 t, heading 0, 0.5 m/s, 0.1 rad/s
    node.on_path(straight_path(t - 1.0))
    command = node.tick(t)
    assert command.reason is None
    # the same step by hand: the frame resized to the network's camera, the waypoint the
    # path's point 2 m ahead in the robot frame
    reference = core(exported, t)
    h, w = node.view_shape
    frame = resize(image_rgb(raw_image(t - 0.05)), h, w)
    x = 0.5 * (t - 0.02)
    waypoint = np.array([np.round(x / 0.25) * 0.25 + 2.0 - x, 0.0])  # path points 0.25 m apart
    expected = reference.controller.step(frame, 0.5, 0.0, 0.1, waypoint, image_time=t - 0.05)
    assert command.speed == pytest.approx(expected.speed, abs=1e-9)
    assert command.steering == pytest.approx(expected.steering, abs=1e-9)
    drive = ackermann_message(TYPES, command, t + 0.25)
    assert drive.drive.speed == pytest.approx(command.speed)
    assert drive.drive.steering_angle == pytest.approx(command.steering)
    assert (drive.header.stamp.sec, drive.header.stamp.nanosec) == (10, 250_000_000)
    typename = "ackermann_msgs/msg/AckermannDriveStamped"
    again = STORE.deserialize_cdr(STORE.serialize_cdr(drive, typename), typename)
    assert again.drive.speed == pytest.approx(command.speed, rel=1e-6)


def test_a_goal_pose_and_a_compressed_frame_drive_too(exported):
    t = 5.0
    node = core(exported, t)
    assert node.on_image(0, jpeg_image(t)) is None
    node.on_odometry(odometry(t))
    node.on_goal(pose_stamped(t, 10.0, 2.0))
    assert node.tick(t).reason is None


def test_missing_and_stale_topics_give_the_safe_command_with_their_reason(exported):
    t = 20.0
    node = core(exported, t, odometry=0.2)
    first = node.tick(t)
    assert first.safe and first.reason == "missing: no odometry yet"
    node.on_odometry(odometry(t - 0.5))
    stale = node.tick(t)
    assert stale.safe and stale.reason == "stale: odometry 500 ms old > 200 ms"
    assert stale.speed < 0.5  # braking from the measured 0.5 m/s
    node.on_odometry(odometry(t))
    assert node.tick(t).reason == "missing: no path or goal yet"
    node.on_path(straight_path(t))
    assert node.tick(t).reason == "missing: no frame of camera view 0"
    broken = jpeg_image(t, np.frombuffer(b"garbage", np.uint8))
    reason = node.on_image(0, broken)
    assert reason.startswith("input: camera view 0: a jpeg image that cannot be decoded")
    node.on_image(0, raw_image(t - 1.0))  # a frame 1 s old: the controller's frame guard
    old = node.tick(t)
    assert old.safe and old.reason.startswith("stale frame: the image is 1000 ms old")
    node.on_image(0, raw_image(t - 0.01))
    assert node.tick(t).reason is None
    assert node.faults == {"missing": 3, "stale": 1, "input": 1}
    assert node.controller.faults["stale frame"] == 1
    unknown = msg("sensor_msgs/msg/Image", header=raw_image(t).header, height=2, width=2,
                  encoding="16UC1", is_bigendian=0, step=4, data=np.zeros(8, np.uint8))
    assert "image encoding '16UC1'" in node.on_image(0, unknown)
    assert math.isfinite(node.tick(t).speed)


def test_a_node_with_obstacle_rmps_needs_a_fresh_scan_and_drives_from_its_returns(exported):
    """``obstacle_rmps``: the scan's valid returns (dropouts and no-returns left out) become
    the controller's obstacle points at the laser's mount; no scan, or a stale one, is the safe
    command."""
    from neural_rmp.ros2.messages import scan_points
    from tests.test_bags import laser_scan, scan_range

    t = 10.0
    controller = Controller.from_file(exported, rate_hz=10.0, guard=Guard(deadline=5.0),
                                      obstacle_rmps=1.0)
    controller.clock = lambda: t
    node = NodeCore(controller, lookahead=2.0)
    node.on_image(0, raw_image(t - 0.05))
    node.on_odometry(odometry(t - 0.02))
    node.on_path(straight_path(t - 1.0))
    assert node.tick(t).reason == "missing: no laser scan yet"
    scan = laser_scan(t - 0.5, 360, -math.pi, math.radians(1.0))
    node.on_scan(scan)
    assert node.tick(t).reason == "stale: laser scan 500 ms old > 200 ms"
    scan = laser_scan(t - 0.05, 360, -math.pi, math.radians(1.0))
    node.on_scan(scan)
    command = node.tick(t)
    assert command.reason is None
    points = node.scan.value
    mount = np.asarray(controller.vehicle.laser_mount)
    ranges = np.hypot(*(points - mount).T)
    bearings = np.arctan2(*(points - mount)[:, ::-1].T)
    np.testing.assert_allclose(ranges, scan_range(bearings), rtol=1e-5)
    assert 300 < len(points) < 360  # dropouts and the blind wedge are no returns
    assert len(scan_points(scan, mount, 100)) <= 100  # a denser scan is thinned
