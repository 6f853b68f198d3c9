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

from ..control_law import _law, _ScalarOps, control_law, law_constants
from ..params import PTSMCParams
from ..robots import RobotModel
from .base import ArrayLike, NominalModelController, RefSample
from .schema import per_joint

#: Up to this many joints the update runs joint by joint on Python floats (the
#: law's scalar fast path, no temporary arrays); beyond, on numpy arrays.
_SCALAR_MAX_JOINTS = 8


def _joint_law(e1: np.ndarray, e2: np.ndarray, params: PTSMCParams, k: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    """:func:`control_law` on arrays (the path for many joints): (u, s, s_a, any cap active)."""
    out = control_law(e1, e2, params, k)
    return out[0], out[1], out[2], bool(out.saturated.any())


def _floats(x, n: int) -> list[float]:
    """``x`` (an (n,) array, or anything that broadcasts to n values) as n Python floats."""
    if type(x) is np.ndarray and x.shape == (n,):
        return x.tolist()
    return np.broadcast_to(np.asarray(x, dtype=float), (n,)).tolist()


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
        n = self.n
        if n > _SCALAR_MAX_JOINTS:
            e1 = q - ref.q
            e2 = dq - ref.dq
            k = self.b0 + self.b1 * np.abs(q) + self.b2 * (dq * dq)  # (24)
            u, s, s_a, saturated = _joint_law(e1, e2, self.params, k)  # (25)-(26)
            acc = u + ref.ddq
        else:  # the same arithmetic joint by joint on floats
            c = law_constants(self.params)
            rows = []
            saturated = False
            for qi, dqi, qd, dqd, ddqd, b0, b1, b2 in zip(
                q.tolist(), dq.tolist(), _floats(ref.q, n), _floats(ref.dq, n), _floats(ref.ddq, n),
                _floats(self.b0, n), _floats(self.b1, n), _floats(self.b2, n),
            ):
                e1i = qi - qd
                e2i = dqi - dqd
                ki = b0 + b1 * abs(qi) + b2 * (dqi * dqi)  # (24)
                ui, si, s_ai, sat = _law(_ScalarOps, e1i, e2i, ki, c)  # (25)-(26)
                saturated |= sat
                rows.append((e1i, e2i, ki, ui, si, s_ai, ui + ddqd))
            cols = np.array(rows).T  # one allocation for all per-joint outputs
            e1, e2, k, u, s, s_a, acc = cols[0], cols[1], cols[2], cols[3], cols[4], cols[5], cols[6]
        tau = self._torque(q, dq, acc)  # (26)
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
        self._set_b_hat(self._init.copy())
        self._rate = np.zeros_like(self._init)
        self._t_prev: float | None = None
        self._last = None

    def _set_b_hat(self, b_hat: np.ndarray, as_list: list[float] | None = None) -> None:
        """Install new (3, n) estimates: a new read-only array each time, so
        earlier ``last.signals`` stay valid; also kept as floats (scalar path)."""
        b_hat.flags.writeable = False
        self._b_hat = b_hat
        self._b_list = b_hat.ravel().tolist() if as_list is None else as_list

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
        rate = self._rate
        if type(rate) is list and self.leakage == 0.0 and self.b_hat_max == math.inf:
            # the default laws on floats (scalar path); same arithmetic as below
            b = [b + dt * r for b, r in zip(self._b_list, rate)]  # forward Euler of (28)
            b_hat = np.array(b)
            b_hat.shape = self._init.shape
            self._set_b_hat(b_hat, b)
            return
        b_hat = self._b_hat + dt * np.reshape(rate, self._init.shape)  # forward Euler of (28)
        if self.leakage > 0.0:
            b_hat -= (1.0 - math.exp(-self.leakage * dt)) * (self._b_hat - self._init)
        if self.b_hat_max < math.inf:
            np.clip(b_hat, 0.0, self.b_hat_max, out=b_hat)
        self._set_b_hat(b_hat)

    def update(self, t: float, q: np.ndarray, dq: np.ndarray, ref: RefSample) -> np.ndarray:
        self._integrate(float(t))
        q = np.asarray(q, dtype=float)
        dq = np.asarray(dq, dtype=float)
        n = self.n
        b_hat = self._b_hat
        b0h, b1h, b2h = b_hat[0], b_hat[1], b_hat[2]
        lambda0, lambda1, lambda2, sqrt_sa_min = self.lambda0, self.lambda1, self.lambda2, self.sqrt_sa_min
        if n > _SCALAR_MAX_JOINTS:
            e1 = q - ref.q
            e2 = dq - ref.dq
            abs_q = np.abs(q)
            dq2 = dq * dq
            k = b0h + b1h * abs_q + b2h * dq2  # (27)
            u, s, s_a, saturated = _joint_law(e1, e2, self.params, k)
            w = np.abs(s) * (1.0 + np.abs(e2) / np.maximum(np.sqrt(np.abs(s_a)), sqrt_sa_min))  # (28), guarded
            self._rate = np.stack((lambda0 * w, lambda1 * w * abs_q, lambda2 * w * dq2))
            acc = u + ref.ddq
        else:  # the same arithmetic joint by joint on floats
            c = law_constants(self.params)
            b = self._b_list
            rows = []
            r0, r1, r2 = [], [], []
            saturated = False
            for qi, dqi, qd, dqd, ddqd, b0, b1, b2 in zip(
                q.tolist(), dq.tolist(), _floats(ref.q, n), _floats(ref.dq, n), _floats(ref.ddq, n),
                b[:n], b[n:2 * n], b[2 * n:],
            ):
                e1i = qi - qd
                e2i = dqi - dqd
                abs_qi = abs(qi)
                dq2i = dqi * dqi
                ki = b0 + b1 * abs_qi + b2 * dq2i  # (27)
                ui, si, s_ai, sat = _law(_ScalarOps, e1i, e2i, ki, c)
                saturated |= sat
                wi = abs(si) * (1.0 + abs(e2i) / max(math.sqrt(abs(s_ai)), sqrt_sa_min))  # (28), guarded
                r0.append(lambda0 * wi)
                r1.append(lambda1 * wi * abs_qi)
                r2.append(lambda2 * wi * dq2i)
                rows.append((e1i, e2i, ki, ui, si, s_ai, ui + ddqd))
            self._rate = r0 + r1 + r2  # the (3, n) rates, flattened
            cols = np.array(rows).T  # one allocation for all per-joint outputs
            e1, e2, k, u, s, s_a, acc = cols[0], cols[1], cols[2], cols[3], cols[4], cols[5], cols[6]
        tau = self._torque(q, dq, acc)  # (27)
        signals = {"s": s, "s_a": s_a, "k": k, "u": u, "b0_hat": b0h, "b1_hat": b1h, "b2_hat": b2h}
        return self._finish(tau, e1, e2, signals, saturated)
