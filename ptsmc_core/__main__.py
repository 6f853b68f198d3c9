"""``python -m ptsmc_core reproduce ...`` (ROS-free)."""
import sys

from .cli import main

sys.exit(main())
