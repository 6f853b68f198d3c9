"""numba, the one compiled dependency, used where a measured gain justified it.

``njit`` compiles with the on-disk cache (compiled once per source change, then loaded);
``jitable`` marks a plain Python function that jitted code may also call, so one source
serves the interpreter (floats or numpy arrays) and the compiled kernels. No fastmath:
compiled results equal the interpreter's float arithmetic operation for operation.
"""
from __future__ import annotations

import numba
from numba.extending import register_jitable as jitable

__all__ = ["njit", "jitable"]


def njit(fn=None, **options):
    """``numba.njit(cache=True, nogil=True, **options)``; usable with or without arguments."""
    options = {"cache": True, "nogil": True, **options}
    if fn is None:
        return lambda f: numba.njit(**options)(f)
    return numba.njit(**options)(fn)
