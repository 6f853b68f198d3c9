"""Controllers for n-joint manipulators: Theorems 2-3 and the robot baselines."""
