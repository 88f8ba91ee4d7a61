"""ros2 launch: the neural_rmp controller node with its parameters (edit or override them:
``ros2 launch neural_rmp/ros2/launch_controller.py model:=/path/cpu_rmp_last.engine``)."""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess
from launch.substitutions import LaunchConfiguration


def generate_launch_description() -> LaunchDescription:
    model = LaunchConfiguration("model")
    return LaunchDescription([
        DeclareLaunchArgument("model", description="exported .onnx or .engine file"),
        DeclareLaunchArgument("rate_hz", default_value="25.0"),
        ExecuteProcess(cmd=["python3", "-m", "neural_rmp.ros2.node", "--ros-args",
                            "-p", ["model:=", model],
                            "-p", ["rate_hz:=", LaunchConfiguration("rate_hz")]],
                       output="screen"),
    ])
