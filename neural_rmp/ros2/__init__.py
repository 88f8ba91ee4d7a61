"""The car's controller as a ROS 2 node: the ROS-free core (message ↔ array conversion, the
topics' freshness, the safe-command rules; tested with rosbags' message classes) and the thin
rclpy wiring (``node``, untested here: rclpy does not install on the development machines).
Runs on Python >= 3.8; imports neither torch nor the training stack."""
