"""The simulator's ``disturbance`` parameter (a list of terms, summed) -> a disturbance.

Each term is a paper profile name (``example3``, ``example5``, ``example6``), ``none``, or a YAML
mapping ``kind: {options}`` for :func:`ptsmc_core.disturbances.make_disturbance` (``sine``,
``step``, ``ramp``, ``noise``) with optional ``t_start`` / ``duration`` keys that window the term,
e.g. ``"sine: {amplitude: [2.0, 1.0], omega: 1.0}"`` or
``"step: {t0: 0.0, value: 5.0, t_start: 1.0, duration: 0.2}"``.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import yaml

from ..disturbances import DISTURBANCE_KINDS, Disturbance, Sum, Window, Zero, make_disturbance


def _term(spec: str, n: int) -> Disturbance:
    parsed = yaml.safe_load(spec) if spec.strip() else "none"
    if isinstance(parsed, str):
        return make_disturbance(parsed, n)
    if not (isinstance(parsed, dict) and len(parsed) == 1):
        raise ValueError(f"term {spec!r} must be a kind ({', '.join(DISTURBANCE_KINDS)}) or 'kind: {{options}}'")
    (kind, options), = parsed.items()
    options = dict(options or {})
    t_start = float(options.pop("t_start", 0.0))
    duration = float(options.pop("duration", math.inf))
    term = make_disturbance(str(kind), n, **options)
    return term if (t_start, duration) == (0.0, math.inf) else Window(term, t_start, duration)


def make_sim_disturbance(terms: Sequence[str], n: int) -> Disturbance:
    """The sum of the ``disturbance`` terms for ``n`` joints (ValueError naming the bad term)."""
    built = []
    for spec in terms:
        try:
            built.append(_term(spec, n))
        except (ValueError, TypeError, yaml.YAMLError) as exc:
            raise ValueError(f"disturbance term {spec!r}: {str(exc).splitlines()[0]}") from None
    return Sum(*built) if built else Zero(n)
