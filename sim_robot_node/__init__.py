"""``sim_robot_node``: the simulated robot (Pinocchio plant) as a ROS 2 node.

Importing this package keeps DDS on this machine (see :mod:`ptsmc_ros.runtime.isolation`), before
rclpy is loaded.
"""
from ptsmc_ros.runtime import isolation as _isolation

_isolation.apply()
