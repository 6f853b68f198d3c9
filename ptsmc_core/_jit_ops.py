"""The control law's scalar operations (``control_law._ScalarOps``) compiled for the kernels.

Passed as ``ops`` to the same :func:`ptsmc_core.control_law._law` source that the
interpreter runs with ``_ScalarOps`` (floats) or ``_ArrayOps`` (numpy arrays).
"""
from __future__ import annotations

import math

from .control_law import _ScalarOps
from .jit import njit

exp = njit(_ScalarOps.exp)
sign = njit(_ScalarOps.sign)
log = njit(_ScalarOps.log)
clip = njit(_ScalarOps.clip)


@njit
def sqrt(x: float) -> float:
    return math.sqrt(x)


@njit
def minimum(a: float, b: float) -> float:
    return min(a, b)


@njit
def any(x: bool) -> bool:  # noqa: A001 - the name _law calls
    return x
