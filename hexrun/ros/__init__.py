"""ROS adapters of hexrun: message conversion, feeding a stabiliser from message streams, the
node's parameter declarations and gait commands, and a ROS 2 node (:mod:`hexrun.ros.node`,
which alone imports rclpy, when it runs). Nothing here imports rosbags or rclpy at import
time."""

from hexrun.ros.feed import StabiliserFeed as StabiliserFeed
from hexrun.ros.messages import IMU_FRAMES as IMU_FRAMES
from hexrun.ros.messages import JointStateAdapter as JointStateAdapter
from hexrun.ros.messages import decision_status as decision_status
from hexrun.ros.messages import imu_orientation as imu_orientation
from hexrun.ros.messages import joint_trajectory as joint_trajectory
from hexrun.ros.types import MessageTypes as MessageTypes

__all__ = ["IMU_FRAMES", "JointStateAdapter", "MessageTypes", "StabiliserFeed",
           "decision_status", "imu_orientation", "joint_trajectory"]
