"""Settling-time theory for Theorem 1: the bound and the phase times.

* ``settling_bound``: Tc1 + Tc2 (Theorem 1).
* ``reaching_phase_time``: with Δ = k = 0, ds/dt = -η(s) exactly (eq. 17), so
  s reaches 0 at ∫_0^|s(0)| ds / |η(s)| <= Tc2 (Lemma 1).
* ``sliding_phase_time``: on s = 0, x1' = -(γ1/Tc1)(α1|x1|^p1 + β1|x1|^q1)^(1/2)
  sign x1 (eq. B5), so |x1| falls from x to tol in
  ∫_tol^x dz / ((γ1/Tc1) (α1 z^p1 + β1 z^q1)^(1/2)) <= Tc1 (Lemma 2).
Both integrals are evaluated by quadrature in log variables (z = e^w), so
x0 = 1000 and s(0) ~ 1e5 are no harder than x0 = 1.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.integrate import quad

from .control_law import log_abs_eta

#: Lower limit of the log-variable integrals (both integrands vanish like a
#: positive power of z = e^w there, so [e^-700, ...] loses nothing).
_W_MIN = -700.0


def settling_bound(params) -> float:
    """Theorem 1's predefined time Tc = Tc1 + Tc2."""
    return params.Tc1 + params.Tc2


def sliding_phase_time(x1: float, params, tol: float = 0.0) -> float:
    """Time for eq. (B5) to bring |x1| from |x1| down to ``tol``."""
    x = abs(x1)
    if x <= tol:
        return 0.0
    log_rate = math.log(params.gamma1 / params.Tc1)
    la, lb = math.log(params.alpha1), math.log(params.beta1)

    def integrand(w: float) -> float:  # z dw / (rate sqrt(α1 z^p1 + β1 z^q1)), z = e^w
        return math.exp(w - log_rate - 0.5 * np.logaddexp(la + params.p1 * w, lb + params.q1 * w))

    lo = math.log(tol) if tol > 0.0 else _W_MIN
    val, _ = quad(integrand, lo, math.log(x), limit=200, epsabs=1e-13, epsrel=1e-11)
    return val


def reaching_phase_time(s0: float, params) -> float:
    """Time for ds/dt = -η(s) (Δ = k = 0) to bring s from ``s0`` to 0.

    Needs ``params.s0 == 0``: with the Remark 12 layer η ~ |s|^(2β2q2-2)/s0
    near 0, the integral diverges and s reaches 0 only asymptotically.
    """
    if params.s0 > 0.0:
        raise ValueError(
            f"s0 = {params.s0:g}: with the boundary layer s reaches 0 only asymptotically; "
            "reaching_phase_time needs s0 = 0"
        )
    s = abs(s0)
    if s == 0.0:
        return 0.0

    def integrand(w: float) -> float:  # ds/η(s) with s = e^w
        return math.exp(w - log_abs_eta(w, params))

    val, _ = quad(integrand, _W_MIN, math.log(s), limit=400, epsabs=1e-13, epsrel=1e-11)
    return val
