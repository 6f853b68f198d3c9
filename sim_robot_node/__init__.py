"""``sim_robot_node``: the simulated robot (Pinocchio plant) as a ROS 2 node.

Importing this package keeps DDS discovery on this machine (``ROS_AUTOMATIC_DISCOVERY_RANGE=
LOCALHOST``) unless the caller chose a range, before rclpy is loaded.
"""
import os

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
