"""Reference parameters of the controller -> a :mod:`ptsmc_core.references` reference."""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ..references import REFERENCE_KINDS, Reference, make_reference
from ..schema import Field

_REF = "reference"
REFERENCE_FIELDS = [
    Field("reference", "string", "hold",
          "reference when no ~/joint_trajectory is active: hold (the default: stay where the arm is), "
          "paper_exponential (Examples 3-5), sine", choices=REFERENCE_KINDS, group=_REF),
    Field("exponential_offset", "double_array", (1.25, 1.25),
          "paper_exponential: q_d,i = offset_i + sum_j coeffs_ij exp(-rates_j t); offset per joint",
          unit="rad or m", group=_REF),
    Field("exponential_coeffs", "double_array", (-1.4, 0.35, 1.0, -0.25),
          "paper_exponential: coefficients c_ij, row-major (joint i, rate j)", unit="rad or m", group=_REF),
    Field("exponential_rates", "double_array", (1.0, 4.0), "paper_exponential: decay rates", unit="1/s",
          group=_REF),
    Field("sine_amplitude", "double_array", (0.1,),
          "sine: q_d = offset + amplitude sin(omega t + phase); one value per joint or one for all",
          unit="rad or m", group=_REF),
    Field("sine_omega", "double_array", (1.0,), "sine: angular frequency per joint or one for all",
          unit="rad/s", group=_REF),
    Field("sine_phase", "double_array", (0.0,), "sine: phase per joint or one for all", unit="rad", group=_REF),
    Field("sine_offset", "double_array", (),
          "sine: offset per joint or one for all; empty = the first measured position", unit="rad or m",
          group=_REF),
    Field("hold_position", "double_array", (), "hold: q_d per joint; empty = the first measured position",
          unit="rad or m", group=_REF),
]
REFERENCE_PARAMS = tuple(f.name for f in REFERENCE_FIELDS)


def _per_joint(name: str, values: Any, n: int) -> np.ndarray:
    a = np.asarray(values, dtype=float)
    if a.size not in (1, n):
        raise ValueError(f"{name} has {a.size} elements, must have 1 or one per joint ({n})")
    return np.broadcast_to(a, (n,)).copy()


def reference_from_values(v: Mapping[str, Any], n: int, q_now: np.ndarray | None) -> Reference:
    """The reference selected by the parameters, for ``n`` joints (ValueError naming parameters);
    ``q_now``: the measured position (the default of ``hold_position`` and ``sine_offset``)."""
    here = np.zeros(n) if q_now is None else np.asarray(q_now, dtype=float)
    kind = v["reference"]
    if kind == "paper_exponential":
        offset, rates = v["exponential_offset"], v["exponential_rates"]
        coeffs = np.asarray(v["exponential_coeffs"], dtype=float)
        if len(offset) != n:
            raise ValueError(f"reference = 'paper_exponential' gives {len(offset)} joint values, must give one "
                             f"per joint ({n}): set exponential_offset, exponential_coeffs, exponential_rates")
        if coeffs.size != len(offset) * len(rates):
            raise ValueError(f"exponential_coeffs has {coeffs.size} elements, must have len(exponential_offset) "
                             f"* len(exponential_rates) = {len(offset) * len(rates)}")
        return make_reference(kind, offset=offset, coeffs=coeffs.reshape(len(offset), len(rates)), rates=rates)
    if kind == "sine":
        arrays = {name: _per_joint(name, v[name], n) for name in ("sine_amplitude", "sine_omega", "sine_phase")}
        offset = _per_joint("sine_offset", v["sine_offset"], n) if v["sine_offset"] else here
        return make_reference(kind, amplitude=arrays["sine_amplitude"], omega=arrays["sine_omega"],
                              phase=arrays["sine_phase"], offset=offset)
    position = _per_joint("hold_position", v["hold_position"], n) if v["hold_position"] else here
    return make_reference(kind, q=position)


REFERENCE_DEFAULTS = {f.name: f.default for f in REFERENCE_FIELDS}
_KIND_PARAMS = {"paper_exponential": "exponential_", "sine": "sine_", "hold": "hold_"}


def check_reference_values(v: Mapping[str, Any], n: int) -> str | None:
    """Why the selected reference, or another kind whose parameters were changed from their
    defaults, cannot be built for ``n`` joints (checked now, not only when switched to)."""
    for kind in REFERENCE_KINDS:
        names = [name for name in REFERENCE_PARAMS if name.startswith(_KIND_PARAMS[kind])]
        if kind != v["reference"] and all(v[name] == REFERENCE_DEFAULTS[name] for name in names):
            continue
        try:
            reference_from_values({**v, "reference": kind}, n, None)
        except ValueError as exc:
            return str(exc) if kind == v["reference"] else f"{exc} (for reference = {kind!r})"
    return None
