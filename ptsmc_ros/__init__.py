"""The ROS 2 layer: the controller node, the runtime both node processes share, the ``ptsmc`` CLI
and the demo.

Importing this package keeps DDS on this machine (see :mod:`ptsmc_ros.runtime.isolation`: with
the default ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, loopback and shared memory only) unless
the user chose otherwise; every module that imports rclpy lives below it, so this is in place
before rclpy is loaded.
"""
from ptsmc_ros.runtime import isolation as _isolation

_isolation.apply()
