"""Reference parameters of the controller -> a :mod:`ptsmc_core.references` reference."""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..references import REFERENCE_KINDS, Reference, make_reference
from ..schema import Field

_REF = "reference"
REFERENCE_FIELDS = [
    Field("reference", "string", "paper_exponential",
          "reference when no ~/joint_trajectory is active: paper_exponential (Examples 3-5), sine "
          "(Example 6 by default), hold", choices=REFERENCE_KINDS, group=_REF),
    Field("exponential_offset", "double_array", (1.25, 1.25),
          "paper_exponential: q_d,i = offset_i + sum_j coeffs_ij exp(-rates_j t); offset per joint",
          unit="rad or m", group=_REF),
    Field("exponential_coeffs", "double_array", (-1.4, 0.35, 1.0, -0.25),
          "paper_exponential: coefficients c_ij, row-major (joint i, rate j)", unit="rad or m", group=_REF),
    Field("exponential_rates", "double_array", (1.0, 4.0), "paper_exponential: decay rates", unit="1/s",
          group=_REF),
    Field("sine_amplitude", "double_array", (1.4, 1.4, 1.0),
          "sine: q_d = offset + amplitude sin(omega t + phase); one value per joint or one for all",
          unit="rad or m", group=_REF),
    Field("sine_omega", "double_array", (2.0,), "sine: angular frequency per joint or one for all",
          unit="rad/s", group=_REF),
    Field("sine_phase", "double_array", (0.0, math.pi / 2, 0.0), "sine: phase per joint or one for all",
          unit="rad", group=_REF),
    Field("sine_offset", "double_array", (0.0,), "sine: offset per joint or one for all", unit="rad or m",
          group=_REF),
    Field("hold_position", "double_array", (), "hold: q_d per joint; empty = the first measured position",
          unit="rad or m", group=_REF),
]
REFERENCE_PARAMS = tuple(f.name for f in REFERENCE_FIELDS)


def reference_from_values(v: Mapping[str, Any], n: int, q_now: np.ndarray | None) -> Reference:
    """The reference selected by the parameters, for ``n`` joints (ValueError naming parameters);
    ``q_now``: the measured position (the ``hold`` reference's default)."""
    kind = v["reference"]
    if kind == "paper_exponential":
        offset, rates = v["exponential_offset"], v["exponential_rates"]
        coeffs = np.asarray(v["exponential_coeffs"], dtype=float)
        if coeffs.size != len(offset) * len(rates):
            raise ValueError(f"exponential_coeffs has {coeffs.size} elements, must have len(exponential_offset) "
                             f"* len(exponential_rates) = {len(offset) * len(rates)}")
        ref = make_reference(kind, offset=offset, coeffs=coeffs.reshape(len(offset), len(rates)), rates=rates)
    elif kind == "sine":
        ref = make_reference(kind, amplitude=v["sine_amplitude"], omega=v["sine_omega"],
                             phase=v["sine_phase"], offset=v["sine_offset"])
    else:
        position = v["hold_position"] or (q_now if q_now is not None else np.zeros(n))
        ref = make_reference(kind, q=position)
    size = np.atleast_1d(ref(0.0).q).size
    if size != n:
        names = [name for name in REFERENCE_PARAMS if name.startswith(kind.split("_")[-1])]
        raise ValueError(f"reference = {kind!r} gives {size} joint values, must give one per joint ({n}): "
                         f"set {', '.join(names)}")
    return ref
