"""Integrators: fixed-step RK4 and a time-rescaled adaptive Dormand-Prince.

``dopri_rescaled`` integrates y' = f(t, y) in the rescaled time τ with
dt/dτ = 1/(1 + |f|) (docs/numerics.md#time-rescaled-integration): the state moves at bounded speed in τ, so
the huge initial |u| of Examples 1-2 costs a few hundred steps. A floor
``h_min`` on the step *in t* keeps step control from stalling on the
non-Lipschitz sliding manifold (sig(s, 1/2) chatters with amplitude
~(h_min κ)²); the floor is in τ (≈ t where |f| is moderate, so the stiff
transient, where τ runs ~|f| times faster than t, is never forced). Halving
``h_min`` and ``rtol`` is the convergence check.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

Rhs = Callable[[float, np.ndarray], np.ndarray]

# Dormand-Prince 5(4) tableau
_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0])
_A = [
    [],
    [1 / 5],
    [3 / 40, 9 / 40],
    [44 / 45, -56 / 15, 32 / 9],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
    [35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84],
]
_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0])
_E = _B - np.array([5179 / 57600, 0.0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40])


def rk4_step(f: Rhs, t: float, y: np.ndarray, h: float) -> np.ndarray:
    """One classical Runge-Kutta step."""
    k1 = f(t, y)
    k2 = f(t + 0.5 * h, y + 0.5 * h * k1)
    k3 = f(t + 0.5 * h, y + 0.5 * h * k2)
    k4 = f(t + h, y + h * k3)
    return y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def dopri_rescaled(
    f: Rhs,
    y0: np.ndarray,
    t_end: float,
    *,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    h_min: float = 1e-5,
    h_max: float = 1e-2,
    max_steps: int = 2_000_000,
    stop: Callable[[float, np.ndarray], bool] | None = None,
    progress: Callable[[float], None] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Integrate ``y' = f(t, y)`` on [0, t_end] in rescaled time.

    ``stop(t, y)`` ends the integration early (e.g. at rest at the origin).
    Returns ``(t, Y, F, n_forced)``: accepted times, states (rows), derivatives
    dy/dt at those points, and how many steps were accepted at the floor.
    """

    def g(y_ext: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t, y = y_ext[0], y_ext[1:]
        dy = f(t, y)
        scale = 1.0 / (1.0 + np.abs(dy).sum())
        return np.concatenate(([scale], dy * scale)), dy

    y = np.concatenate(([0.0], np.asarray(y0, dtype=float)))
    k0, dy = g(y)
    ts, ys, fs = [0.0], [y[1:].copy()], [dy]
    h = min(h_max, 1e-6) / k0[0]  # τ-step
    n_forced = 0
    k = np.empty((7, y.size))
    for _ in range(max_steps):
        t = y[0]
        if t >= t_end:
            break
        # keep dt = h k0[0] within [h_min, h_max] and do not overshoot t_end much
        dt_per_tau = k0[0]
        h_lo = h_min
        h = max(h_lo, min(h, h_max / dt_per_tau, max(t_end - t, 1e-300) / dt_per_tau * 1.0000001))
        while True:
            k[0] = k0
            for i in range(1, 7):
                k[i], _ = g(y + h * np.dot(_A[i], k[:i]))
            y_new = y + h * (_B @ k)
            err_vec = h * (_E @ k)
            scale = atol + rtol * np.maximum(np.abs(y), np.abs(y_new))
            err = float(np.sqrt(np.mean((err_vec / scale) ** 2)))
            if err <= 1.0 or h <= h_lo:
                if err > 1.0:
                    n_forced += 1
                break
            h = max(h_lo, h * max(0.2, 0.9 * err ** -0.2))
        y = y_new
        k0, dy = g(y)
        ts.append(y[0])
        ys.append(y[1:].copy())
        fs.append(dy)
        if progress is not None:
            progress(y[0])
        if stop is not None and stop(y[0], y[1:]):
            break
        h = h * min(5.0, 0.9 * err ** -0.2) if err > 0 else h * 5.0
    else:
        raise RuntimeError(f"integration did not reach t = {t_end} in {max_steps} steps (stopped at t = {y[0]:.6g})")
    return np.array(ts), np.array(ys), np.array(fs), n_forced
