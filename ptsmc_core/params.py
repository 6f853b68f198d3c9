"""The controller parameters of Theorems 1-3, declared once in a schema."""

from __future__ import annotations

from .constants import c1 as _c1
from .constants import gamma1 as _gamma1
from .constants import gamma2 as _gamma2
from .schema import POSITIVE, Field, Interval, Rule, Schema, build_dataclass, open_interval

#: Values clamped beyond these before evaluating the law (see control_law).
_SA_MAX = 1e280

PTSMC_SCHEMA = Schema.of(
    [
        Field(
            "alpha1",
            "double",
            4.0,
            "sliding-surface gain on sig(e1, p1) (eq. 13)",
            Interval(0.0, 1e6, lo_open=True),
            group="sliding",
        ),
        Field(
            "beta1",
            "double",
            0.25,
            "sliding-surface gain on sig(e1, q1) (eq. 13)",
            Interval(0.0, 1e6, lo_open=True),
            group="sliding",
        ),
        Field(
            "p1",
            "double",
            1.1,
            "low power of the sliding surface, 1 <= p1 < 2 (eq. 13)",
            Interval(1.0, 2.0, hi_open=True),
            group="sliding",
        ),
        Field(
            "q1",
            "double",
            5.0,
            "high power of the sliding surface, q1 > 2 (eq. 13)",
            Interval(2.0, 20.0, lo_open=True),
            group="sliding",
        ),
        Field(
            "alpha2",
            "double",
            1e-3,
            "reaching-law exponential gain (eq. 15)",
            Interval(0.0, 1e3, lo_open=True),
            group="reaching",
        ),
        Field(
            "beta2", "double", 1.0, "reaching-law power factor, 3/2 < beta2*q2 < 2 (eq. 15)", POSITIVE, group="reaching"
        ),
        Field(
            "p2",
            "double",
            1.25,
            "reaching-law exponent inside exp (eq. 15)",
            Interval(0.0, 10.0, lo_open=True),
            group="reaching",
        ),
        Field("q2", "double", 1.6, "reaching-law power, 3/2 < beta2*q2 < 2 (eq. 15)", POSITIVE, group="reaching"),
        Field(
            "Tc1", "double", 1.2, "predefined time of the sliding phase", Interval(1e-3, 1e3), unit="s", group="time"
        ),
        Field(
            "Tc2", "double", 0.8, "predefined time of the reaching phase", Interval(1e-3, 1e3), unit="s", group="time"
        ),
        Field(
            "s0", "double", 0.0, "boundary-layer width of Remark 12 (0 = off)", Interval(0.0, 1e3), group="smoothing"
        ),
        Field(
            "boundary_layer",
            "string",
            "both",
            "what the boundary layer smooths when s0 > 0: 'both' = sig(s, 2*beta2*q2-3) and k*sign(s); "
            "'power' = only the power term (Remark 12 as printed)",
            choices=("both", "power"),
            group="smoothing",
        ),
    ],
    [
        Rule("beta2*q2", ("beta2", "q2"), lambda v: v["beta2"] * v["q2"], open_interval(1.5, 2.0)),
    ],
)


class _Derived:
    """Read-only derived constants of a PTSMCParams."""

    def __post_init__(self) -> None:
        g1 = _gamma1(self.alpha1, self.beta1, self.p1, self.q1)
        g2 = _gamma2(self.alpha2, self.beta2, self.p2, self.q2, self.Tc2)
        cc = _c1(g1, self.Tc1)
        object.__setattr__(self, "_gamma1", g1)
        object.__setattr__(self, "_gamma2", g2)
        object.__setattr__(self, "_c1", cc)
        # |e1| beyond which c1 (alpha1 |e1|^p1 + beta1 |e1|^q1) would leave double range.
        object.__setattr__(self, "_x1_max", max(1.0, (_SA_MAX / (cc * (self.alpha1 + self.beta1))) ** (1.0 / self.q1)))

    @property
    def gamma1(self) -> float:
        """γ1 of Theorem 1 (sliding phase)."""
        return self._gamma1

    @property
    def gamma2(self) -> float:
        """γ2 of Theorem 1 (reaching phase; includes 1/Tc2)."""
        return self._gamma2

    @property
    def c1(self) -> float:
        """c1 = 2 γ1² / Tc1² (eq. 13)."""
        return self._c1

    @property
    def Tc(self) -> float:
        """Predefined time Tc = Tc1 + Tc2."""
        return self.Tc1 + self.Tc2

    @property
    def x1_max(self) -> float:
        return self._x1_max


PTSMCParams = build_dataclass(
    "PTSMCParams",
    PTSMC_SCHEMA,
    base=_Derived,
    doc=(
        "Parameters of the predefined-time law (15)/(26): validated on construction "
        "(ValueError naming the parameter, value and rule); read-only gamma1, gamma2, c1, Tc."
    ),
)
PTSMCParams.__module__ = __name__

#: Example 1-2 parameters (Tc1 = Tc2 = 1).
EXAMPLE1_PARAMS = dict(
    alpha1=4.0, beta1=0.25, p1=1.5, q1=3.0, alpha2=1e-3, beta2=1.0, p2=1.0, q2=1.75, Tc1=1.0, Tc2=1.0, s0=0.0
)
#: Example 3-6 parameters.
EXAMPLE3_PARAMS = dict(
    alpha1=4.0, beta1=0.25, p1=1.1, q1=5.0, alpha2=1e-3, beta2=1.0, p2=1.25, q2=1.6, Tc1=1.2, Tc2=0.8, s0=0.02
)
