"""Shared test helpers (ROS processes, the probe node, CLI runs); fixtures are in ``conftest.py``."""
