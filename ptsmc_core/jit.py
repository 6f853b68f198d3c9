"""numba, the one compiled dependency: where a measured gain justified it (issue 6).

``njit`` compiles with the on-disk cache (compiled once per source change, then loaded);
``jitable`` marks a plain Python function that jitted code may also call, so one source
serves the interpreter (floats or numpy arrays) and the compiled kernels. No fastmath:
compiled results equal the interpreter's float arithmetic operation for operation.
"""
from __future__ import annotations

import numba
import numpy as np
from numba.extending import register_jitable as jitable

__all__ = ["njit", "jitable"]


def njit(fn=None, **options):
    """``numba.njit(cache=True, nogil=True, **options)``; usable with or without arguments."""
    options = {"cache": True, "nogil": True, **options}
    if fn is None:
        return lambda f: numba.njit(**options)(f)
    return numba.njit(**options)(fn)


def warm_up() -> float:
    """Compile (or load from the cache) every kernel; returns the seconds it took.

    The first run after installing or editing a kernel's module compiles (~10 s); later
    processes load the cache in well under a second. ``make test``/``make demo`` call this
    first so that no node compiles in the middle of its start-up.
    """
    import time

    from .params import EXAMPLE3_PARAMS
    from .references import ExponentialReference
    from .robot_control.factory import make_controller
    from .robots import RobotSpec, robot_pair
    from .sim.compiled_plant import sine_values
    from .sim.robot import PlantStepper

    t0 = time.perf_counter()
    plant, nominal = robot_pair(RobotSpec("two_link"), RobotSpec("two_link_nominal"))
    for kind in ("ptsmc", "adaptive"):  # their constructors compile their kernels
        make_controller(kind, nominal, dict(EXAMPLE3_PARAMS))
    PlantStepper(plant, [0.0, 0.0])  # compiles the plant's ABA/RK4
    ExponentialReference()(0.0)
    sine_values(np.zeros((1, 4, 2)), np.zeros(1))
    return time.perf_counter() - t0
