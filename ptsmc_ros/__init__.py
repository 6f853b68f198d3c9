"""The ROS 2 layer: the controller node, the runtime both node processes share, the ``ptsmc`` CLI
and the demo.

Importing this package keeps DDS discovery on this machine (``ROS_AUTOMATIC_DISCOVERY_RANGE=
LOCALHOST``) unless the caller chose a range; every module that imports rclpy lives below it, so
the default is in place before rclpy is loaded.
"""
import os

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
