"""Joint-space reference trajectories: ``ref(t) -> RefSample(q, dq, ddq)``.

The paper's Example 3-5 exponential trajectory, Example 6's sinusoids, a
hold, a user function and sampled data (cubic spline, held at the ends), plus
:func:`make_reference` to pick one by name (for parameters).
"""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, Protocol

import numpy as np
from scipy.interpolate import BPoly, CubicHermiteSpline, CubicSpline

from .jit import njit
from .robot_control.base import RefSample

ArrayLike = Sequence[float] | np.ndarray | float


class Reference(Protocol):
    def __call__(self, t: float) -> RefSample:
        """Desired q, dq, ddq at time t."""


def _vec(x: ArrayLike) -> np.ndarray:
    return np.atleast_1d(np.asarray(x, dtype=float))


def _frozen(q: np.ndarray) -> RefSample:
    """A constant sample (read-only arrays: it is returned on every call)."""
    q = np.array(q, dtype=float)
    zeros = np.zeros(q.size)
    for a in (q, zeros):
        a.flags.writeable = False
    return RefSample(q, zeros, zeros)


class ExponentialReference:
    """q_d,i = offset_i + Σ_j coeffs[i][j] exp(-rates[j] t), exact derivatives.

    Defaults: the paper's Examples 3-5, q_d1 = 1.25 - 7/5 e^-t + 7/20 e^-4t,
    q_d2 = 1.25 + e^-t - 1/4 e^-4t.
    """

    def __init__(
        self,
        offset: ArrayLike = (1.25, 1.25),
        coeffs: Sequence[Sequence[float]] = ((-1.4, 0.35), (1.0, -0.25)),
        rates: ArrayLike = (1.0, 4.0),
    ) -> None:
        self.offset = _vec(offset)
        self.coeffs = np.atleast_2d(np.asarray(coeffs, dtype=float))
        self.rates = _vec(rates)
        if self.coeffs.shape != (self.offset.size, self.rates.size):
            raise ValueError(
                f"coeffs has shape {self.coeffs.shape}, must be (len(offset), len(rates)) = "
                f"({self.offset.size}, {self.rates.size})"
            )

        rates = self.rates
        self._neg_rates = -rates
        self._c1 = -rates * self.coeffs  # dq_d coefficients
        self._c2 = rates * rates * self.coeffs  # ddq_d coefficients

    def __call__(self, t: float) -> RefSample:
        out = np.empty((3, self.offset.size))
        _exponential(float(t), self.offset, self.coeffs, self._c1, self._c2, self._neg_rates, out)
        return RefSample(out[0], out[1], out[2])


@njit
def _exponential(t, offset, c0, c1, c2, neg_rates, out):
    """q = offset + Σ_j c0_ij e^(-r_j t), dq = Σ_j c1_ij e^(-r_j t), ddq = Σ_j c2_ij e^(-r_j t)."""
    m = neg_rates.shape[0]
    ex = np.empty(m)
    for j in range(m):
        ex[j] = math.exp(neg_rates[j] * t)
    for i in range(offset.shape[0]):
        q = dq = ddq = 0.0
        for j in range(m):
            q += c0[i, j] * ex[j]
            dq += c1[i, j] * ex[j]
            ddq += c2[i, j] * ex[j]
        out[0, i] = offset[i] + q
        out[1, i] = dq
        out[2, i] = ddq


class SinusoidReference:
    """q_d = offset + amplitude sin(omega t + phase), elementwise (broadcast).

    Defaults: Example 6, (1.4 sin 2t, 1.4 cos 2t, sin 2t).
    """

    def __init__(
        self,
        amplitude: ArrayLike = (1.4, 1.4, 1.0),
        omega: ArrayLike = 2.0,
        phase: ArrayLike = (0.0, math.pi / 2, 0.0),
        offset: ArrayLike = 0.0,
    ) -> None:
        try:
            arrays = np.broadcast_arrays(_vec(amplitude), _vec(omega), _vec(phase), _vec(offset))
        except ValueError:
            raise ValueError(
                f"amplitude {amplitude!r}, omega {omega!r}, phase {phase!r}, offset {offset!r} "
                "have incompatible lengths"
            ) from None
        self.amplitude, self.omega, self.phase, self.offset = (a.copy() for a in arrays)

    def __call__(self, t: float) -> RefSample:
        out = np.empty((3, self.amplitude.size))
        _sinusoid(float(t), self.amplitude, self.omega, self.phase, self.offset, out)
        return RefSample(out[0], out[1], out[2])


@njit
def _sinusoid(t, amplitude, omega, phase, offset, out):
    """q = offset + a sin(w t + phase), dq = a w cos(.), ddq = -a w w sin(.) (equal-length arrays)."""
    for i in range(amplitude.shape[0]):
        a, w = amplitude[i], omega[i]
        arg = w * t + phase[i]
        sn = math.sin(arg)
        out[0, i] = offset[i] + a * sn
        out[1, i] = a * w * math.cos(arg)
        out[2, i] = -a * w * w * sn


class HoldReference:
    """Constant q_d (dq_d = ddq_d = 0)."""

    def __init__(self, q: ArrayLike) -> None:
        self._sample = _frozen(_vec(q))

    def __call__(self, t: float) -> RefSample:
        return self._sample


class CallableReference:
    """q_d = fn(t); dq_d, ddq_d from ``dfn``/``ddfn`` if given, else central
    differences (steps ~ eps^(1/3) and eps^(1/4) relative to max(1, |t|);
    fn is evaluated at t ± h, so it must accept slightly negative t)."""

    def __init__(
        self,
        fn: Callable[[float], ArrayLike],
        dfn: Callable[[float], ArrayLike] | None = None,
        ddfn: Callable[[float], ArrayLike] | None = None,
    ) -> None:
        self.fn, self.dfn, self.ddfn = fn, dfn, ddfn

    def __call__(self, t: float) -> RefSample:
        q = _vec(self.fn(t))
        scale = max(1.0, abs(t))
        if self.dfn is not None:
            dq = _vec(self.dfn(t))
        else:
            h1 = 6e-6 * scale
            dq = (_vec(self.fn(t + h1)) - _vec(self.fn(t - h1))) / (2.0 * h1)
        if self.ddfn is not None:
            ddq = _vec(self.ddfn(t))
        else:
            h2 = 1.2e-4 * scale
            ddq = (_vec(self.fn(t + h2)) - 2.0 * q + _vec(self.fn(t - h2))) / (h2 * h2)
        return RefSample(q, dq, ddq)


class SampledReference:
    """Interpolated samples (t_k, q_k[, dq_k[, ddq_k]]), held at the ends.

    Only q: C² cubic spline with zero end velocity (``bc_type="clamped"``),
    so holding q(t0) / q(tN) outside [t0, tN] is C¹. With dq: cubic Hermite;
    with dq and ddq: quintic Hermite. Outside [t0, tN] the reference holds
    the end position with dq_d = ddq_d = 0. ``q`` is (N, n), or (N,) for one
    joint.
    """

    def __init__(
        self,
        t: ArrayLike,
        q: np.ndarray | Sequence[Sequence[float]],
        dq: np.ndarray | Sequence[Sequence[float]] | None = None,
        ddq: np.ndarray | Sequence[Sequence[float]] | None = None,
    ) -> None:
        t = np.asarray(t, dtype=float)
        if t.ndim != 1 or t.size < 2:
            raise ValueError(f"t must be a 1-D array of at least 2 times, got shape {t.shape}")
        if not np.all(np.isfinite(t)) or not np.all(np.diff(t) > 0.0):
            raise ValueError("t must be finite and strictly increasing")
        q = self._samples("q", q, t.size)
        self.n = q.shape[1]
        if ddq is not None and dq is None:
            raise ValueError("ddq given without dq: pass dq too (or neither)")
        if dq is None:
            self._spline = CubicSpline(t, q, axis=0, bc_type="clamped")
        elif ddq is None:
            self._spline = CubicHermiteSpline(t, q, self._samples("dq", dq, t.size, self.n), axis=0)
        else:
            dq = self._samples("dq", dq, t.size, self.n)
            ddq = self._samples("ddq", ddq, t.size, self.n)
            self._spline = BPoly.from_derivatives(t, np.stack((q, dq, ddq), axis=1))
        self._d1 = self._spline.derivative(1)
        self._d2 = self._spline.derivative(2)
        self.t0, self.t1 = float(t[0]), float(t[-1])
        self._start, self._end = _frozen(q[0]), _frozen(q[-1])

    @staticmethod
    def _samples(name: str, x: Any, n_t: int, n: int | None = None) -> np.ndarray:
        a = np.asarray(x, dtype=float)
        if a.ndim == 1:
            a = a[:, None]
        if a.ndim != 2 or a.shape[0] != n_t or (n is not None and a.shape[1] != n):
            want = f"({n_t}, {n})" if n is not None else f"({n_t}, n_joints) or ({n_t},)"
            raise ValueError(f"{name} has shape {np.shape(x)}, must be {want}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name} must be finite")
        return a

    def __call__(self, t: float) -> RefSample:
        if t < self.t0:
            return self._start
        if t > self.t1:
            return self._end
        return RefSample(self._spline(t), self._d1(t), self._d2(t))


REFERENCE_KINDS = ("paper_exponential", "sine", "hold")


def make_reference(kind: str, **kw: Any) -> Reference:
    """A reference by name: "paper_exponential" (ExponentialReference, Examples
    3-5 by default), "sine" (SinusoidReference, Example 6 by default), "hold"
    (HoldReference, needs ``q``); ``kw`` go to the class."""
    classes = {"paper_exponential": ExponentialReference, "sine": SinusoidReference, "hold": HoldReference}
    if kind not in classes:
        raise ValueError(f"reference = {kind!r} must be one of {', '.join(REFERENCE_KINDS)}")
    return classes[kind](**kw)
