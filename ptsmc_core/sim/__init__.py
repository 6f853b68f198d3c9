"""Closed-loop simulation: second-order systems (adaptive, time-rescaled) and
robots (fixed-step, the step function shared with the ROS sim node)."""
