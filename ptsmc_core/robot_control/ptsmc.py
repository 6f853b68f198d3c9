"""The paper's robot controllers: Theorem 2 (eq. 24-26) and Theorem 3 (eq. 27-28).

Per joint i, with e1 = q - q_d, e2 = dq - dq_d (spec §3), u_i is the law of
:func:`ptsmc_core.control_law.control_law` with switching gain k_i, and

    τ = M0(q) (u + ddq_d) + C0(q, dq) dq + G0(q)  = B^-1 (u - F)   (26)/(27), B = M0^-1, F of (23)

so that de2/dt = u + D (eq. 23) with D = M0^-1 ρ the coupling uncertainty.
Gains are plain attributes replaced through ``set_params`` between updates
(the ROS node changes Tc1 live); adaptive estimates survive such changes.
"""
from __future__ import annotations

import math

import numpy as np

from ..control_law import control_law
from ..params import PTSMCParams
from ..robots import RobotModel
from .base import ArrayLike, NominalModelController, RefSample
from .schema import per_joint

#: Up to this many joints the law is evaluated joint by joint on its scalar fast
#: path (about 6x faster than the array path at 2 joints, break-even near 10).
_SCALAR_MAX_JOINTS = 8


def _joint_law(e1: np.ndarray, e2: np.ndarray, params: PTSMCParams, k: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    """:func:`control_law` per joint: (u, s, s_a, any cap active)."""
    if e1.size > _SCALAR_MAX_JOINTS:
        out = control_law(e1, e2, params, k)
        return out[0], out[1], out[2], bool(out.saturated.any())
    rows = [control_law(a, b, params, c) for a, b, c in zip(e1.tolist(), e2.tolist(), k.tolist())]
    u, s, s_a = np.array(rows).T
    return u, s, s_a, any(r.saturated for r in rows)


class PTSMCController(NominalModelController):
    """Theorem 2: k_i = b0_i + b1_i |q_i| + b2_i |dq_i|² (eq. 24) on the
    absolute joint position and velocity."""

    name = "proposed"
    label = "proposed PTSMC (Theorem 2)"

    def __init__(
        self,
        nominal: RobotModel,
        params: PTSMCParams,
        b0: ArrayLike | float = 9.5,
        b1: ArrayLike | float = 2.2,
        b2: ArrayLike | float = 2.8,
        effort_limit: ArrayLike | None = None,
    ) -> None:
        super().__init__(nominal, effort_limit)
        self.params = params
        self.set_params(b0=b0, b1=b1, b2=b2)

    def set_params(
        self,
        params: PTSMCParams | None = None,
        *,
        b0: ArrayLike | float | None = None,
        b1: ArrayLike | float | None = None,
        b2: ArrayLike | float | None = None,
    ) -> None:
        """Replace the law's parameters and/or the bounds (None = keep;
        nothing changes if one is invalid)."""
        bounds = {n: per_joint(n, v, self.n) for n, v in (("b0", b0), ("b1", b1), ("b2", b2)) if v is not None}
        if params is not None:
            self.params = params
        self.__dict__.update(bounds)

    def reset(self) -> None:
        self._last = None

    def update(self, t: float, q: np.ndarray, dq: np.ndarray, ref: RefSample) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        dq = np.asarray(dq, dtype=float)
        e1 = q - ref.q
        e2 = dq - ref.dq
        k = self.b0 + self.b1 * np.abs(q) + self.b2 * (dq * dq)  # (24)
        u, s, s_a, saturated = _joint_law(e1, e2, self.params, k)  # (25)-(26)
        tau = self._torque(q, dq, u + ref.ddq)  # (26)
        return self._finish(tau, e1, e2, {"s": s, "s_a": s_a, "k": k, "u": u}, saturated)


class AdaptivePTSMCController(NominalModelController):
    """Theorem 3: k̂_i = b̂0_i + b̂1_i |q_i| + b̂2_i |dq_i|² (eq. 27) with

        w_i = |s_i| (1 + |e2_i| / max(sqrt|s_a,i|, sqrt_sa_min))    (28) + guard
        d b̂0/dt = λ0 w,  d b̂1/dt = λ1 w |q|,  d b̂2/dt = λ2 w |dq|²

    integrated by forward Euler over the time elapsed since the previous
    update (the rates of that update; first update dt = 0; a step backwards in
    time integrates nothing). Options, off by default (the paper's laws only
    grow): ``leakage`` σ adds -σ (b̂ - b̂(0)) to each law (integrated exactly,
    e^(-σ dt)); ``b_hat_max`` projects every estimate onto [0, b_hat_max].
    """

    name = "proposed_adaptive"
    label = "proposed adaptive PTSMC (Theorem 3)"

    def __init__(
        self,
        nominal: RobotModel,
        params: PTSMCParams,
        lambda0: float = 0.3,
        lambda1: float = 0.3,
        lambda2: float = 0.1,
        b0_hat_init: ArrayLike | float = 0.0,
        b1_hat_init: ArrayLike | float = 0.0,
        b2_hat_init: ArrayLike | float = 0.0,
        sqrt_sa_min: float = 1e-6,
        leakage: float = 0.0,
        b_hat_max: float = math.inf,
        effort_limit: ArrayLike | None = None,
    ) -> None:
        super().__init__(nominal, effort_limit)
        self.params = params
        self._init = np.zeros((3, self.n))
        self.lambda0 = self.lambda1 = self.lambda2 = self.leakage = 0.0
        self.sqrt_sa_min, self.b_hat_max = 1e-6, math.inf
        self.set_params(
            lambda0=lambda0, lambda1=lambda1, lambda2=lambda2, b0_hat_init=b0_hat_init,
            b1_hat_init=b1_hat_init, b2_hat_init=b2_hat_init, sqrt_sa_min=sqrt_sa_min,
            leakage=leakage, b_hat_max=b_hat_max,
        )
        self.reset()

    def set_params(
        self,
        params: PTSMCParams | None = None,
        *,
        lambda0: float | None = None,
        lambda1: float | None = None,
        lambda2: float | None = None,
        b0_hat_init: ArrayLike | float | None = None,
        b1_hat_init: ArrayLike | float | None = None,
        b2_hat_init: ArrayLike | float | None = None,
        sqrt_sa_min: float | None = None,
        leakage: float | None = None,
        b_hat_max: float | None = None,
    ) -> None:
        """Replace parameters (None = keep; nothing changes if one is
        invalid). The current estimates are kept; new ``b*_hat_init`` take
        effect at :meth:`reset` (and as the leakage target)."""
        scalars = {"lambda0": lambda0, "lambda1": lambda1, "lambda2": lambda2, "leakage": leakage,
                   "sqrt_sa_min": sqrt_sa_min, "b_hat_max": b_hat_max}
        new = {n: float(v) if v is not None else getattr(self, n) for n, v in scalars.items()}
        for name in ("lambda0", "lambda1", "lambda2", "leakage"):
            if not new[name] >= 0.0:
                raise ValueError(f"{name} = {new[name]} must be >= 0")
        for name in ("sqrt_sa_min", "b_hat_max"):
            if not new[name] > 0.0:
                raise ValueError(f"{name} = {new[name]} must be > 0")
        init = self._init.copy()
        for i, (name, value) in enumerate((("b0_hat_init", b0_hat_init), ("b1_hat_init", b1_hat_init),
                                           ("b2_hat_init", b2_hat_init))):
            if value is not None:
                init[i] = per_joint(name, value, self.n)
        if (init > new["b_hat_max"]).any():
            raise ValueError(f"initial estimates {init.tolist()} exceed b_hat_max = {new['b_hat_max']}")
        if params is not None:
            self.params = params
        self.__dict__.update(new)
        self._init = init

    def reset(self) -> None:
        """Estimates back to b*_hat_init; forget the time of the last update."""
        self._b_hat = self._init.copy()
        self._b_hat.flags.writeable = False
        self._rate = np.zeros_like(self._init)
        self._t_prev: float | None = None
        self._last = None

    @property
    def b0_hat(self) -> np.ndarray:
        return self._b_hat[0]

    @property
    def b1_hat(self) -> np.ndarray:
        return self._b_hat[1]

    @property
    def b2_hat(self) -> np.ndarray:
        return self._b_hat[2]

    def _integrate(self, t: float) -> None:
        dt = 0.0 if self._t_prev is None else max(t - self._t_prev, 0.0)
        self._t_prev = t
        if dt == 0.0:
            return
        b_hat = self._b_hat + dt * self._rate  # forward Euler of (28)
        if self.leakage > 0.0:
            b_hat -= (1.0 - math.exp(-self.leakage * dt)) * (self._b_hat - self._init)
        if self.b_hat_max < math.inf:
            np.clip(b_hat, 0.0, self.b_hat_max, out=b_hat)
        b_hat.flags.writeable = False
        self._b_hat = b_hat  # a new array: earlier ``last.signals`` stay valid

    def update(self, t: float, q: np.ndarray, dq: np.ndarray, ref: RefSample) -> np.ndarray:
        self._integrate(float(t))
        q = np.asarray(q, dtype=float)
        dq = np.asarray(dq, dtype=float)
        e1 = q - ref.q
        e2 = dq - ref.dq
        abs_q = np.abs(q)
        dq2 = dq * dq
        b0h, b1h, b2h = self._b_hat
        k = b0h + b1h * abs_q + b2h * dq2  # (27)
        u, s, s_a, saturated = _joint_law(e1, e2, self.params, k)
        w = np.abs(s) * (1.0 + np.abs(e2) / np.maximum(np.sqrt(np.abs(s_a)), self.sqrt_sa_min))  # (28), guarded
        self._rate = np.stack((self.lambda0 * w, self.lambda1 * w * abs_q, self.lambda2 * w * dq2))
        tau = self._torque(q, dq, u + ref.ddq)  # (27)
        signals = {"s": s, "s_a": s_a, "k": k, "u": u, "b0_hat": b0h, "b1_hat": b1h, "b2_hat": b2h}
        return self._finish(tau, e1, e2, signals, saturated)
