"""The paper's set-ups in one place: gains of Examples 3-4, Table 1, initial states, step sizes.

The robot-controller schema (:mod:`ptsmc_core.robot_control.schema`) takes its defaults from
here, the controllers' constructors take theirs from the schema, and the reproductions, the
Monte Carlo runs and the generated params files use the same dictionaries. Keys are the
schema's (and the ROS controller node's) parameter names.
"""
from __future__ import annotations

import math
from typing import Any

from .params import EXAMPLE1_PARAMS, EXAMPLE3_PARAMS

__all__ = [
    "CONTROLLERS", "DT", "EXAMPLE1_PARAMS", "EXAMPLE3_GAINS", "EXAMPLE3_PARAMS", "EXAMPLE3_REFERENCE",
    "EXAMPLE4_GAINS", "EXAMPLE6_NOMINAL_MASS_SCALE", "EXAMPLE6_REFERENCE", "NO_EFFORT_LIMIT", "Q0_RRP",
    "Q0_TWO_LINK", "TABLE1", "T_END",
]

#: Control, plant (RK4) and log step of the reproductions [s] (the Example 3 disturbance has a 100 Hz term).
DT = 1e-4
#: Horizon of every robot experiment [s]: covers the slowest settling (NFTSMC, ~3 s) plus a 1 s window.
T_END = 5.0
#: Initial joint positions: the two-link arm of Examples 3-5 and the comparison, Example 6's RRP arm.
Q0_TWO_LINK = (-1.0, 0.0)
Q0_RRP = (1.0, 0.0, 0.8)
#: Example 6 gives no nominal model: the controller uses the stand-in with every mass x0.8.
EXAMPLE6_NOMINAL_MASS_SCALE = 0.8

#: Theorem 2 bounds of Example 3 (eq. 24), one value for every joint.
EXAMPLE3_GAINS: dict[str, Any] = dict(b0=(9.5,), b1=(2.2,), b2=(2.8,))
#: Theorem 3 adaptation of Example 4 (eq. 28): rates and initial estimates.
EXAMPLE4_GAINS: dict[str, Any] = dict(lambda0=0.3, lambda1=0.3, lambda2=0.1, b0_hat_init=(0.0,),
                                      b1_hat_init=(0.0,), b2_hat_init=(0.0,))
#: Table 1: the baselines' gains.
TABLE1: dict[str, dict[str, float]] = {
    "fixed_tsmc": dict(fixed_tsmc_delta=0.01, fixed_tsmc_p=0.5, fixed_tsmc_q=1.2, fixed_tsmc_r=1.2, fixed_tsmc_k=1.0,
                       fixed_tsmc_K0=5.0, fixed_tsmc_K1=10.0, fixed_tsmc_K2=10.0, fixed_tsmc_b0=12.0,
                       fixed_tsmc_b1=12.0),
    "nftsmc": dict(nftsmc_gamma1=5.0, nftsmc_gamma2=5.0 / 3.0, nftsmc_M1=1.0, nftsmc_M2=2.0, nftsmc_b0=12.0,
                   nftsmc_b1=2.2, nftsmc_b2=2.8),
    "sopsmc": dict(sopsmc_k=0.0, sopsmc_Tc0=0.5, sopsmc_Tc1=1.0, sopsmc_Tc2=1.0, sopsmc_m0=1.0, sopsmc_m1=1.0,
                   sopsmc_m2=1.0, sopsmc_q0=0.5, sopsmc_q1=0.3, sopsmc_q2=0.5),
}
#: Example 6's reference q_d = (1.4 sin 2t, 1.4 cos 2t, sin 2t) as the controller node's parameters.
EXAMPLE6_REFERENCE: dict[str, Any] = dict(reference="sine", sine_amplitude=(1.4, 1.4, 1.0), sine_omega=(2.0,),
                                          sine_phase=(0.0, math.pi / 2, 0.0), sine_offset=(0.0,))
#: Examples 3-5's reference (the node's default reference is hold).
EXAMPLE3_REFERENCE: dict[str, Any] = dict(reference="paper_exponential")
#: The paper's runs have no actuator limit: the reproductions override the models' default ratings.
NO_EFFORT_LIMIT: dict[str, Any] = {"effort_limit": (math.inf,)}
#: The comparison's controllers: result key -> (controller kind, schema values).
CONTROLLERS: dict[str, tuple[str, dict[str, Any]]] = {
    "proposed": ("ptsmc", {**EXAMPLE3_PARAMS, **EXAMPLE3_GAINS}),
    "proposed_adaptive": ("adaptive", {**EXAMPLE3_PARAMS, **EXAMPLE4_GAINS}),
    "fixed_tsmc": ("fixed_tsmc", TABLE1["fixed_tsmc"]),
    "nftsmc": ("nftsmc", TABLE1["nftsmc"]),
    "sopsmc": ("sopsmc", TABLE1["sopsmc"]),
}
