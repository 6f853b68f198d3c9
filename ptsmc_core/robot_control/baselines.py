"""Robot baselines of the paper's comparison (docs/equations.md#robot-baselines, Table 1 gains).

All use e = q - q_d, de = dq - dq_d and the nominal model. With
F = -M0^-1 (C0 dq + G0) - ddq_d the error dynamics are dde = M0^-1 τ + F + D,
so the printed outputs τ = M0 v (7a, v containing -F) and τ = M0 (v - F) (7b)
are both ``τ = M0(q) (w + ddq_d) + C0 dq + G0`` with w the F-free part; that
is how they are evaluated here (one RNEA call).

Regularizations (documented epsilons):
- 7a: s/||s|| -> s / max(||s||, NFTSMC_S_EPS);
- 7b: the linear zone |e| < δ of ψ (part of the law);
- 7c: |e1|^(-q1) in Φ' -> max(|e1|, SOPSMC_E_EPS)^(-q1).
"""
from __future__ import annotations

import math

import numpy as np

from ..control_law import sig
from ..robots import RobotModel
from .base import ArrayLike, NominalModelController, RefSample
from .schema import DEFAULTS as _D

#: Below this ||s|| the unit vector s/||s|| of NFTSMC becomes s/NFTSMC_S_EPS (0 at s = 0).
NFTSMC_S_EPS = 1e-9
#: Floor on |e1| in SOPSMC's Φ'(e1) ∝ |e1|^(-q1) (as the second-order SOPSMC_EPS).
SOPSMC_E_EPS = 1e-9


def _merge(obj: object, names: tuple[str, ...], gains: dict[str, float],
           nonnegative: tuple[str, ...]) -> dict[str, float]:
    """The current gains of ``obj`` updated with ``gains`` (checked: known names, >= 0 where required)."""
    unknown = sorted(set(gains) - set(names))
    if unknown:
        raise ValueError(f"unknown gain(s) {unknown}; valid: {list(names)}")
    merged = {n: getattr(obj, n) for n in names if hasattr(obj, n)}
    merged.update({n: float(v) for n, v in gains.items()})
    for name in nonnegative:
        if not merged[name] >= 0.0:
            raise ValueError(f"{name} = {merged[name]} must be >= 0")
    return merged


class NFTSMCController(NominalModelController):
    """Nonsingular fast terminal SMC (Yang & Yang 2011; docs/equations.md#nftsmc, unit gains,
    Γ1, Γ2 read as the exponents γ1, γ2)::

        s = e + sig(e, γ1) + sig(de, γ2)
        ρ = ||M0^-1(q)||_2 (b0 + b1 ||q|| + b2 ||dq||²)
        w = -(1/γ2)(1 + γ1 |e|^(γ1-1)) sig(de, 2-γ2) - M2 s - (ρ + M1) s/||s||
    """

    name = "nftsmc"
    GAINS = ("gamma1", "gamma2", "M1", "M2", "b0", "b1", "b2")
    label = "NFTSMC (Yang & Yang 2011)"

    def __init__(
        self,
        nominal: RobotModel,
        gamma1: float = _D["nftsmc_gamma1"],
        gamma2: float = _D["nftsmc_gamma2"],
        M1: float = _D["nftsmc_M1"],
        M2: float = _D["nftsmc_M2"],
        b0: float = _D["nftsmc_b0"],
        b1: float = _D["nftsmc_b1"],
        b2: float = _D["nftsmc_b2"],
        effort_limit: ArrayLike | None = None,
    ) -> None:
        super().__init__(nominal, effort_limit)
        self.set_params(gamma1=gamma1, gamma2=gamma2, M1=M1, M2=M2, b0=b0, b1=b1, b2=b2)

    def set_params(self, **gains: float) -> None:
        """Replace any of gamma1, gamma2, M1, M2, b0, b1, b2."""
        g = _merge(self, self.GAINS, gains, ("M1", "M2", "b0", "b1", "b2"))
        if not (1.0 < g["gamma2"] < 2.0 and g["gamma1"] > g["gamma2"]):
            raise ValueError(f"gamma1 = {g['gamma1']}, gamma2 = {g['gamma2']} must satisfy 1 < gamma2 < 2, "
                             "gamma1 > gamma2")
        self.__dict__.update(g)

    def reset(self) -> None:
        self._last = None

    def update(self, t: float, q: np.ndarray, dq: np.ndarray, ref: RefSample) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        dq = np.asarray(dq, dtype=float)
        e = q - ref.q
        de = dq - ref.dq
        g1, g2 = self.gamma1, self.gamma2
        s = e + sig(e, g1) + sig(de, g2)
        M0 = self.nominal.mass_matrix(q)
        inv_norm = 1.0 / np.linalg.eigvalsh(M0)[0]  # ||M0^-1||_2 for symmetric positive-definite M0
        rho = inv_norm * (self.b0 + self.b1 * math.sqrt(q @ q) + self.b2 * (dq @ dq))
        unit = s / max(math.sqrt(s @ s), NFTSMC_S_EPS)
        w = -(1.0 + g1 * np.abs(e) ** (g1 - 1.0)) * sig(de, 2.0 - g2) / g2 - self.M2 * s - (rho + self.M1) * unit
        tau = self._torque(q, dq, w + ref.ddq)
        return self._finish(tau, e, de, {"s": s, "rho": np.full(self.n, rho), "u": w}, False)


class FixedTSMCController(NominalModelController):
    """Fixed-time terminal SMC after Su, Zheng, Mercorelli 2020 (docs/equations.md#fixed-tsmc,
    reconstructed)::

        ā = max(|e|, δ), W = ā^p + ā^q
        ψ(e)  = W^k sign(e)                        |e| >= δ;  W^k e/δ inside
        ψ'(e) = k W^(k-1)(p ā^(p-1) + q ā^(q-1))   |e| >= δ;  W^k/δ inside
        s = de + ψ(e)
        w = -ψ'(e) de - K0 s - K1 sig(s, p) - K2 sig(s, r) - (b0 + b1 ||dq||) sign(s)
    """

    name = "fixed_tsmc"
    GAINS = ("delta", "p", "q", "r", "k", "K0", "K1", "K2", "b0", "b1")
    label = "Fixed TSMC (Su et al. 2020) (reconstructed)"

    def __init__(
        self,
        nominal: RobotModel,
        delta: float = _D["fixed_tsmc_delta"],
        p: float = _D["fixed_tsmc_p"],
        q: float = _D["fixed_tsmc_q"],
        r: float = _D["fixed_tsmc_r"],
        k: float = _D["fixed_tsmc_k"],
        K0: float = _D["fixed_tsmc_K0"],
        K1: float = _D["fixed_tsmc_K1"],
        K2: float = _D["fixed_tsmc_K2"],
        b0: float = _D["fixed_tsmc_b0"],
        b1: float = _D["fixed_tsmc_b1"],
        effort_limit: ArrayLike | None = None,
    ) -> None:
        super().__init__(nominal, effort_limit)
        self.set_params(delta=delta, p=p, q=q, r=r, k=k, K0=K0, K1=K1, K2=K2, b0=b0, b1=b1)

    def set_params(self, **gains: float) -> None:
        """Replace any of delta, p, q, r, k, K0, K1, K2, b0, b1."""
        g = _merge(self, self.GAINS, gains,
                   ("K0", "K1", "K2", "b0", "b1"))
        for name in ("delta", "p", "q", "r", "k"):
            if not g[name] > 0.0:
                raise ValueError(f"{name} = {g[name]} must be > 0")
        self.__dict__.update(g)

    def reset(self) -> None:
        self._last = None

    def psi(self, e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(ψ(e), ψ'(e)), elementwise."""
        d, p, q, k = self.delta, self.p, self.q, self.k
        a = np.maximum(np.abs(e), d)
        W = a**p + a**q
        Wk = W**k
        outside = np.abs(e) >= d
        psi = np.where(outside, Wk * np.sign(e), Wk * e / d)
        dpsi = np.where(outside, k * W ** (k - 1.0) * (p * a ** (p - 1.0) + q * a ** (q - 1.0)), Wk / d)
        return psi, dpsi

    def update(self, t: float, q: np.ndarray, dq: np.ndarray, ref: RefSample) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        dq = np.asarray(dq, dtype=float)
        e = q - ref.q
        de = dq - ref.dq
        psi, dpsi = self.psi(e)
        s = de + psi
        gain = self.b0 + self.b1 * math.sqrt(dq @ dq)
        w = -dpsi * de - self.K0 * s - self.K1 * sig(s, self.p) - self.K2 * sig(s, self.r) - gain * np.sign(s)
        tau = self._torque(q, dq, w + ref.ddq)
        return self._finish(tau, e, de, {"s": s, "u": w}, False)


def phi(x: np.ndarray, m: float, q: float, T: float) -> np.ndarray:
    """Φ_{m,q}(x; T) = (π/(2qT)) (|x|^(1-q)/m + m |x|^(1+q)) sign(x) (docs/equations.md#sopsmc-second-order)."""
    a = np.abs(x)
    return (math.pi / (2.0 * q * T)) * (a ** (1.0 - q) / m + m * a ** (1.0 + q)) * np.sign(x)


def dphi(x: np.ndarray, m: float, q: float, T: float) -> np.ndarray:
    """dΦ/dx, with |x|^(-q) regularized as max(|x|, SOPSMC_E_EPS)^(-q)."""
    a = np.abs(x)
    return (math.pi / (2.0 * q * T)) * ((1.0 - q) * np.maximum(a, SOPSMC_E_EPS) ** (-q) / m + m * (1.0 + q) * a**q)


class SOPSMCController(NominalModelController):
    """Second-order predefined-time SMC after Jiménez-Rodríguez et al. 2017
    (docs/equations.md#sopsmc-robot, per joint, reconstructed)::

        σ   = e2 + Φ_{m1,q1}(e1; Tc1)
        u_n = -Φ'_{m1,q1}(e1) e2 - Φ_{m2,q2}(σ; Tc2)
        ξ   = σ - σ(0) + ∫ Φ_{m2,q2}(σ) dt
        u   = u_n - Φ_{m0,q0}(ξ; Tc0) - k sign(ξ)

    σ(0) is taken at the first update after construction/reset; the integral
    is forward Euler over the time between updates (a step backwards in time
    integrates nothing).
    """

    name = "sopsmc"
    GAINS = ("k", "Tc0", "Tc1", "Tc2", "m0", "m1", "m2", "q0", "q1", "q2")
    label = "SOPSMC (Jiménez-Rodríguez et al. 2017) (reconstructed)"

    def __init__(
        self,
        nominal: RobotModel,
        k: float = _D["sopsmc_k"],
        Tc0: float = _D["sopsmc_Tc0"],
        Tc1: float = _D["sopsmc_Tc1"],
        Tc2: float = _D["sopsmc_Tc2"],
        m0: float = _D["sopsmc_m0"],
        m1: float = _D["sopsmc_m1"],
        m2: float = _D["sopsmc_m2"],
        q0: float = _D["sopsmc_q0"],
        q1: float = _D["sopsmc_q1"],
        q2: float = _D["sopsmc_q2"],
        effort_limit: ArrayLike | None = None,
    ) -> None:
        super().__init__(nominal, effort_limit)
        self.set_params(k=k, Tc0=Tc0, Tc1=Tc1, Tc2=Tc2, m0=m0, m1=m1, m2=m2, q0=q0, q1=q1, q2=q2)
        self.reset()

    def set_params(self, **gains: float) -> None:
        """Replace any of k, Tc0, Tc1, Tc2, m0, m1, m2, q0, q1, q2 (the integral state is kept)."""
        g = _merge(self, self.GAINS, gains, ("k",))
        for name in ("Tc0", "Tc1", "Tc2", "m0", "m1", "m2"):
            if not g[name] > 0.0:
                raise ValueError(f"{name} = {g[name]} must be > 0")
        for name in ("q0", "q1", "q2"):
            if not 0.0 < g[name] < 1.0:
                raise ValueError(f"{name} = {g[name]} must lie in (0, 1)")
        self.__dict__.update(g)

    def reset(self) -> None:
        self._sigma0: np.ndarray | None = None
        self._integral = np.zeros(self.n)
        self._phi2 = np.zeros(self.n)
        self._t_prev: float | None = None
        self._last = None

    @property
    def xi_integral(self) -> np.ndarray:
        """∫ Φ_{m2,q2}(σ) dt so far."""
        return self._integral

    def update(self, t: float, q: np.ndarray, dq: np.ndarray, ref: RefSample) -> np.ndarray:
        t = float(t)
        if self._t_prev is not None and t > self._t_prev:
            self._integral = self._integral + (t - self._t_prev) * self._phi2  # forward Euler
        self._t_prev = t
        q = np.asarray(q, dtype=float)
        dq = np.asarray(dq, dtype=float)
        e1 = q - ref.q
        e2 = dq - ref.dq
        sigma = e2 + phi(e1, self.m1, self.q1, self.Tc1)
        phi2 = phi(sigma, self.m2, self.q2, self.Tc2)
        if self._sigma0 is None:
            self._sigma0 = sigma
        xi = sigma - self._sigma0 + self._integral
        u = (-dphi(e1, self.m1, self.q1, self.Tc1) * e2 - phi2 - phi(xi, self.m0, self.q0, self.Tc0)
             - self.k * np.sign(xi))
        self._phi2 = phi2
        tau = self._torque(q, dq, u + ref.ddq)
        return self._finish(tau, e1, e2, {"s": sigma, "xi": xi, "u": u}, False)

