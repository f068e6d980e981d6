"""ROS 2 launch file for hexstab-node, for a robot computer with a ROS 2 install (launch and
launch_ros are not on PyPI: without them, start ``hexstab-node --ros-args --params-file
hexstab.yaml`` directly, docs/ros2.md).

``ros2 launch hexstab.launch.py params:=/path/hexstab.yaml``. hexstab is a pip package, not an
ament one: the node is started as the ``hexstab-node`` script of the Python environment where
``pip install -e '.[ros2]'`` put it (the ``executable`` argument; default: found on PATH).
"""

import shutil

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription([
        DeclareLaunchArgument("params", description="the node's YAML parameter file"),
        DeclareLaunchArgument("executable",
                              default_value=shutil.which("hexstab-node") or "hexstab-node",
                              description="the hexstab-node script"),
        DeclareLaunchArgument("trajectory_topic",
                              default_value="/joint_trajectory_controller/joint_trajectory",
                              description="the joint_trajectory_controller's command topic"),
        Node(executable=LaunchConfiguration("executable"), name="hexstab", output="screen",
             parameters=[LaunchConfiguration("params")],
             remappings=[("~/joint_trajectory", LaunchConfiguration("trajectory_topic"))]),
    ])
