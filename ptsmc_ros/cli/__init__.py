"""ros2cli-compatible ``param``, ``topic`` and ``node`` verbs for the ``ptsmc`` console script.

The discovery-range default is set by the parent package ``ptsmc_ros`` before rclpy is imported.
"""
