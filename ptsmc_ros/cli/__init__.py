"""ros2cli-compatible ``param``, ``topic`` and ``node`` verbs for the ``ptsmc`` console script.

Importing this package keeps DDS discovery on loopback unless the caller chose a range; it must
happen before rclpy is imported, which every submodule guarantees by living in this package.
"""
import os

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
