"""``ptsmc_controller``: the paper's robot controllers (and the baselines) as a ROS 2 node."""
