"""Joint-torque bounds -> the acceleration-level bounds b0, b1, b2 of eq. (24), through M0.

The law acts on e2' = u + D with D = M0(q)^-1 rho (eq. 23): the uncertainty bound
k_i = b0_i + b1_i |q_i| + b2_i dq_i^2 must cover |D_i|, an *acceleration* [rad/s^2 or m/s^2],
not a torque. A torque-level bound |rho_j| <= d0_j + d1_j |q_j| + d2_j dq_j^2 gives

    |D_i| <= sum_j |M0^-1(q)_ij| (d0_j + d1_j |q_j| + d2_j dq_j^2),

so b0_i = max_q sum_j |M0^-1(q)_ij| d0_j (and b1_i, b2_i the same with d1, d2: exact when the
position and velocity terms come from joint i itself, a bound per joint otherwise), the maximum
taken over configurations sampled in the joint range and along the run's reference.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..robots import RobotModel


@dataclass
class BoundsGuidance:
    """The bounds, the worst-case |M0^-1| per joint and where they were sampled."""

    b: dict[str, list[float]]  #: "b0" (and "b1", "b2") per joint
    inv_mass_max: list[float]  #: max_q sum_j |M0^-1(q)_ij| per unit torque on every joint [1/(kg m^2)]
    inv_diag_max: list[float]  #: max_q M0^-1(q)_ii: a unit torque on joint i alone
    n_configurations: int

    def as_dict(self) -> dict:
        return {**self.b, "inv_mass_row_sum_max": self.inv_mass_max, "inv_mass_diag_max": self.inv_diag_max,
                "n_configurations": self.n_configurations}


def sample_configurations(nominal: RobotModel, n: int, seed: int = 0,
                          extra: np.ndarray | None = None) -> np.ndarray:
    """``n`` configurations uniform in the nominal model's joint range (infinite limits: [-pi, pi]
    (rad or m)), plus the rows of ``extra``."""
    lower, upper = (np.array(x, dtype=float) for x in nominal.position_limits)
    bad = ~(np.isfinite(lower) & np.isfinite(upper) & (upper > lower))
    lower[bad], upper[bad] = -math.pi, math.pi
    q = np.random.default_rng(seed).uniform(lower, upper, (n, nominal.nv))
    return q if extra is None else np.vstack((q, np.asarray(extra, dtype=float).reshape(-1, nominal.nv)))


def acceleration_bounds(nominal: RobotModel, d0: Sequence[float], d1: Sequence[float] | None = None,
                        d2: Sequence[float] | None = None, *, samples: int = 2000, seed: int = 0,
                        extra: np.ndarray | None = None) -> BoundsGuidance:
    """b0 (b1, b2 when d1, d2 are given) from torque bounds per joint (one value: every joint)."""
    n = nominal.nv
    torque = {}
    for name, d in (("b0", d0), ("b1", d1), ("b2", d2)):
        if d is None:
            continue
        arr = np.asarray(d, dtype=float).ravel()
        if arr.size not in (1, n) or not np.all(np.isfinite(arr) & (arr >= 0.0)):
            raise ValueError(f"the torque bound for {name} takes one value >= 0 or one per joint ({n}), got {list(d)}")
        torque[name] = np.broadcast_to(arr, (n,))
    qs = sample_configurations(nominal, samples, seed, extra)
    row = np.zeros(n)
    diag = np.zeros(n)
    worst = {name: np.zeros(n) for name in torque}
    for q in qs:
        inv = np.abs(np.linalg.inv(nominal.mass_matrix(q)))
        row = np.maximum(row, inv.sum(axis=1))
        diag = np.maximum(diag, np.diag(inv))
        for name, d in torque.items():
            worst[name] = np.maximum(worst[name], inv @ d)
    return BoundsGuidance({k: v.tolist() for k, v in worst.items()}, row.tolist(), diag.tolist(), len(qs))
