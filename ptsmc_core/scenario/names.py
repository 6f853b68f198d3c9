"""Names shared by both nodes and the tools (no imports: the CLI reads them at start-up)."""
from pathlib import Path

#: The node names (also the params files' section keys).
CONTROLLER_NODE = "ptsmc_controller"
SIM_NODE = "sim_robot"
#: The built-in scenarios' params files (``params/<scenario>.yaml`` in the repository).
PARAMS_DIR = Path(__file__).resolve().parents[2] / "params"
