"""The ROS 2 node (``python -m neural_rmp.ros2.node --ros-args -p model:=FILE``, or ``ros2 launch
neural_rmp/ros2/launch_controller.py model:=FILE``): subscribes the camera(s), odometry and a
path or goal (and a laser scan with ``obstacle_rmps``), publishes
``ackermann_msgs/AckermannDriveStamped`` at the controller's rate through
:class:`neural_rmp.ros2.core.NodeCore`, so a missing or stale topic is the safe command with its
reason logged.

Parameters: ``model`` (the exported .onnx or .engine), ``rate_hz`` (25), ``cameras`` (image
topics, one per view; a topic ending in ``compressed`` is a CompressedImage), ``odom``
(``/odom``), ``path`` (``/plan``; empty: use ``goal``), ``goal`` (``/goal_pose``), ``drive``
(``/drive``), ``lookahead`` (m), ``max_frame_age``, ``odometry_age`` and ``scan_age`` (s),
``obstacle_rmps`` (0: off; w > 0: an rmp head combined with the obstacle RMPs of ``scan``'s
returns, ``/scan``, at weight w: ``Controller(obstacle_rmps=w)``).

Thin wiring only: rclpy cannot be installed on the development machines, so this module is not
run by the tests; its logic is the core's, which is.
"""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:  # pragma: no cover - needs a ROS 2 install
    import rclpy
    from ackermann_msgs import msg as ackermann
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry, Path
    from rclpy.node import Node
    from sensor_msgs.msg import CompressedImage, Image, LaserScan
    from std_msgs.msg import Header

    from neural_rmp.ros2.core import Ages, NodeCore, ackermann_message
    from neural_rmp.runtime.controller import Controller, Guard

    class Types:
        AckermannDriveStamped = ackermann.AckermannDriveStamped
        AckermannDrive = ackermann.AckermannDrive

    Types.Header, Types.Time = Header, Time

    class ControllerNode(Node):
        def __init__(self) -> None:
            super().__init__("neural_rmp_controller")
            p = {name: self.declare_parameter(name, default).value for name, default in (
                ("model", ""), ("rate_hz", 25.0), ("cameras", ["/camera/image_raw"]),
                ("odom", "/odom"), ("path", "/plan"), ("goal", "/goal_pose"),
                ("drive", "/drive"), ("lookahead", 5.0), ("max_frame_age", 0.2),
                ("odometry_age", 0.2), ("scan", "/scan"), ("scan_age", 0.2),
                ("obstacle_rmps", 0.0))}
            weight = float(p["obstacle_rmps"]) or None
            controller = Controller.from_file(p["model"], rate_hz=float(p["rate_hz"]),
                                              guard=Guard(max_frame_age=p["max_frame_age"]),
                                              obstacle_rmps=weight)
            self.core = NodeCore(controller, float(p["lookahead"]),
                                 Ages(odometry=float(p["odometry_age"]),
                                      scan=float(p["scan_age"])))
            if weight is not None:
                self.create_subscription(LaserScan, p["scan"], self.core.on_scan, 1)
            for view, topic in enumerate(p["cameras"]):
                kind = CompressedImage if topic.endswith("compressed") else Image
                self.create_subscription(kind, topic, lambda m, v=view: self._image(v, m), 1)
            self.create_subscription(Odometry, p["odom"], self.core.on_odometry, 5)
            if p["path"]:
                self.create_subscription(Path, p["path"], self.core.on_path, 1)
            else:
                self.create_subscription(PoseStamped, p["goal"], self.core.on_goal, 1)
            self.publisher = self.create_publisher(ackermann.AckermannDriveStamped,
                                                   p["drive"], 1)
            self.create_timer(1.0 / float(p["rate_hz"]), self._tick)

        def _now(self) -> float:
            return self.get_clock().now().nanoseconds * 1e-9

        def _image(self, view: int, msg) -> None:
            reason = self.core.on_image(view, msg)
            if reason:
                self.get_logger().warning(reason, throttle_duration_sec=1.0)

        def _tick(self) -> None:
            now = self._now()
            command = self.core.tick(now)
            if command.reason:
                self.get_logger().warning(f"safe command: {command.reason}",
                                          throttle_duration_sec=1.0)
            self.publisher.publish(ackermann_message(Types, command, now))

    rclpy.init(args=argv)
    node = ControllerNode()
    try:
        rclpy.spin(node)
    finally:
        node.destroy_node()
        rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
