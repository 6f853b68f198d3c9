"""ptsmc_core: predefined-time sliding-mode control (ROS-free).

The paper's laws (Theorems 1-3), baselines, robot models, references,
disturbances, fixed-step closed-loop simulation, metrics and reproductions.
"""
from .constants import gamma1, gamma2, lemma2_gamma
from .control_law import ControlOutput, control_law, eta, sig, surface
from .params import EXAMPLE1_PARAMS, EXAMPLE3_PARAMS, PTSMC_SCHEMA, PTSMCParams

__all__ = [
    "PTSMCParams", "control_law", "ControlOutput", "PTSMC_SCHEMA", "EXAMPLE1_PARAMS",
    "EXAMPLE3_PARAMS", "eta", "sig", "surface", "gamma1", "gamma2", "lemma2_gamma",
]
__version__ = "0.1.0"
