"""Benchmark 2: the offline closed loop of Example 3, as a real-time factor.

Candidate: ``simulate_robot`` on Example 3 (two-link arm, Theorem 2, 5 s, control and plant
step 1e-4 s, RK4, zero-order hold, full log) - the library's own loop, which runs it fused (one
compiled loop: ``run.metadata["loop"] == "fused"``). Also timed in the same run: the same call
with ``loop="python"`` (the Python-driven loop, bit-identical results).
Comparison, in the same run: the same closed loop written the way a user would without this
library, ``scipy.integrate.solve_ivp`` (RK45, ``max_step=1e-4``) with the controller called
inside the right-hand side. The ratio compares the two on the same horizon (``--horizon``,
default 1 s), alternating runs; the headline real-time factor is the full 5 s run.

    python benchmarks/bench_closed_loop.py [--rounds 3] [--horizon 1.0]
"""
from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numpy as np
from _common import emit, log, median, summary
from scipy.integrate import solve_ivp

from ptsmc_core.disturbances import example3_disturbance
from ptsmc_core.paper import DT, EXAMPLE3_GAINS, Q0_TWO_LINK, T_END
from ptsmc_core.params import EXAMPLE3_PARAMS
from ptsmc_core.references import ExponentialReference
from ptsmc_core.robot_control.factory import make_controller
from ptsmc_core.robots import RobotSpec, robot_pair
from ptsmc_core.sim.loop import simulate_robot


def _setup():
    plant, nominal = robot_pair(RobotSpec("two_link"), RobotSpec("two_link_nominal"))
    ctrl = make_controller("ptsmc", nominal, {**EXAMPLE3_PARAMS, **EXAMPLE3_GAINS})
    return plant, ctrl, ExponentialReference(), example3_disturbance()


def library_run(t_end: float, loop: str = "auto") -> tuple[float, dict]:
    """Wall time of simulate_robot on Example 3 over [0, t_end] (and its CPU time in the details)."""
    plant, ctrl, ref, dist = _setup()
    t0, c0 = time.perf_counter(), time.process_time()
    run = simulate_robot(plant, ctrl, ref, Q0_TWO_LINK, None, t_end, disturbance=dist, dt_control=DT, loop=loop)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return wall, {"e_final": np.abs(run.e[-1]).max().item(), "steps": run.n_samples - 1,
                  "loop": run.metadata["loop"], "cpu_s": cpu}


def solve_ivp_run(t_end: float) -> tuple[float, dict]:
    """Wall time of the hand-written solve_ivp loop (controller inside the RHS)."""
    plant, ctrl, ref, dist = _setup()
    nv = plant.nv

    def rhs(t, x):
        q, dq = x[:nv], x[nv:]
        tau = ctrl.update(t, q, dq, ref(t))
        return np.concatenate((dq, plant.forward_dynamics(q, dq, tau + dist(t))))

    x0 = np.concatenate((np.asarray(Q0_TWO_LINK, float), np.zeros(nv)))
    t0 = time.perf_counter()
    sol = solve_ivp(rhs, (0.0, t_end), x0, method="RK45", max_step=DT)
    wall = time.perf_counter() - t0
    e = sol.y[:nv, -1] - ref(sol.t[-1]).q
    return wall, {"e_final": float(np.abs(e).max()), "steps": int(sol.t.size - 1), "nfev": int(sol.nfev),
                  "status": int(sol.status)}


def run(rounds: int = 3, horizon: float = 1.0, t_full: float = T_END) -> dict:
    runs: dict[str, list[float]] = {"lib": [], "python": [], "ivp": []}
    info = {}
    library_run(0.01)  # warm-up: numba kernels load from the cache (or compile) here, not in a timing
    library_run(0.01, "python")
    solve_ivp_run(0.01)
    calls = {"lib": library_run, "python": lambda t: library_run(t, "python"), "ivp": solve_ivp_run}
    for r in range(rounds):  # alternate the order
        for name in (list(calls) if r % 2 == 0 else list(calls)[::-1]):
            wall, meta = calls[name](horizon)
            runs[name].append(horizon / wall)
            info[name] = meta
            log(f"closed loop {name} [0, {horizon:g}] s: RTF {horizon / wall:.3f} ({meta})")
    full, full_cpu = [], []
    for _ in range(2):
        wall, meta = library_run(t_full)
        full.append(t_full / wall)
        full_cpu.append(t_full / meta["cpu_s"])
        log(f"closed loop library [0, {t_full:g}] s: wall {wall:.3f} s, RTF {t_full / wall:.3f}, "
            f"per CPU second {t_full / meta['cpu_s']:.3f} ({meta})")
    rtf_lib, rtf_py, rtf_ivp, rtf_full = median(runs["lib"]), median(runs["python"]), median(runs["ivp"]), median(full)
    ratio = rtf_lib / rtf_ivp
    line = summary(
        "closed_loop_rtf", rtf_full, "sim s/wall s", ratio,
        f"solve_ivp RK45 max_step=1e-4 with the controller in the RHS (RTF {rtf_ivp:.3g} vs library "
        f"{rtf_lib:.3g} on [0, {horizon:g}] s)",
        f"Example 3, {t_full:g} s, dt 1e-4 s, RK4, loop {info['lib']['loop']}; Python-driven loop RTF "
        f"{rtf_py:.3g} ({rtf_lib / rtf_py:.3g}x); per CPU second {median(full_cpu):.3g}",
    )
    return {"name": "closed_loop_rtf", "line": line, "rtf_full": rtf_full, "rtf_full_runs": full,
            "rtf_full_per_cpu_s": full_cpu, "rtf_library_horizon": runs["lib"],
            "rtf_python_loop_horizon": runs["python"],
            "rtf_solve_ivp_horizon": runs["ivp"], "horizon_s": horizon, "speedup_vs_solve_ivp": ratio,
            "speedup_vs_python_loop": rtf_lib / rtf_py, "details": info}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--horizon", type=float, default=1.0)
    ap.add_argument("--t-full", type=float, default=T_END)
    a = ap.parse_args(argv)
    emit(run(a.rounds, a.horizon, a.t_full))


if __name__ == "__main__":
    main()
