"""Time constants of Lemmas 1 and 2 (docs/equations.md#lemma-constants).

All formulas carry the paper's names; ``Γ`` is :func:`math.gamma`.
"""
from __future__ import annotations

import math


def lemma2_gamma(alpha: float, beta: float, p: float, q: float, k: float) -> float:
    """γ of Lemma 2 (eq. 4): ∫_0^∞ (α z^p + β z^q)^(-k) dz, needs kp < 1 < kq.

    ``dV/dt <= -(γ/Tc)(α V^p + β V^q)^k`` then settles within ``Tc``.
    """
    if not (k * p < 1.0 < k * q):
        raise ValueError(f"Lemma 2 needs k*p < 1 < k*q, got k*p = {k * p:.6g}, k*q = {k * q:.6g}")
    m_p = (1.0 - k * p) / (q - p)
    m_q = (k * q - 1.0) / (q - p)
    return (
        math.gamma(m_p) * math.gamma(m_q)
        / (alpha**k * math.gamma(k) * (q - p))
        * (alpha / beta) ** m_p
    )


def gamma1(alpha1: float, beta1: float, p1: float, q1: float) -> float:
    """Sliding-phase constant γ1 (Theorem 1, Lemma 2 with k = 1/2).

    m_p = (2 - p1) / (2 (q1 - p1)), m_q = (q1 - 2) / (2 (q1 - p1)).
    """
    return lemma2_gamma(alpha1, beta1, p1, q1, 0.5)


def gamma2(alpha2: float, beta2: float, p2: float, q2: float, Tc2: float) -> float:
    """Reaching-phase constant γ2 (Theorem 1, Lemma 1 on V1 = s²/2).

    γ2 = α2^((β2 q2 - 2)/p2) Γ((2 - β2 q2)/p2) / (p2 Tc2); needs 3/2 < β2 q2 < 2.
    """
    bq = beta2 * q2
    return alpha2 ** ((bq - 2.0) / p2) * math.gamma((2.0 - bq) / p2) / (p2 * Tc2)


def c1(gamma1_: float, Tc1: float) -> float:
    """c1 = 2 γ1² / Tc1² (eq. 13 and Appendix B; docs/equations.md#factor-2-in-c1)."""
    return 2.0 * gamma1_**2 / Tc1**2
