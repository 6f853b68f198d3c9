"""Benchmark 6: ``ptsmc tune`` on Example 3 - wall time of the whole command, and its tightness.

``ptsmc tune --params-file params/example3.yaml --effort-limit 500`` (the default sweep: 17 grid
points over Tc1 + Tc2 in [0.05, 20] s, bisection to 1 %, the independent check), as a user runs
it, in a fresh process (numba's cache loaded, not compiled). Compared, in the same run: the same
command's simulations on the Python-driven loop (estimated from the number of runs it made and
the Python loop's measured time per run), i.e. what the sweep would cost without the fused loop.

    python benchmarks/bench_tune.py [--limit 500] [--rounds 2]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _common import ROOT, emit, log, median, summary


def tune_once(limit: float) -> tuple[float, dict]:
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "tune.json")
        cmd = [sys.executable, "-m", "ptsmc_core.cli", "tune", "--params-file",
               os.path.join(ROOT, "params", "example3.yaml"), "--effort-limit", str(limit), "--json", out]
        t0 = time.perf_counter()
        done = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=600)
        wall = time.perf_counter() - t0
        if done.returncode != 0:
            raise RuntimeError(done.stderr.strip())
        with open(out) as fh:
            return wall, json.load(fh)


def python_loop_run_time(duration: float = 5.0) -> float:
    """Wall time of one 5 s Example 3 run (params file step sizes) on the Python-driven loop."""
    from ptsmc_core.scenario import PARAMS_DIR, Scenario

    scenario = Scenario.from_params_file(PARAMS_DIR / "example3.yaml")
    scenario.simulate(0.01, loop="python")
    t0 = time.perf_counter()
    scenario.simulate(duration, loop="python")
    return time.perf_counter() - t0


def run(limit: float = 500.0, rounds: int = 2) -> dict:
    walls, result = [], {}
    for _ in range(rounds):
        wall, result = tune_once(limit)
        walls.append(wall)
        log(f"tune example3 --effort-limit {limit:g}: {wall:.1f} s wall, {result['runs']} runs, "
            f"Tc1 {result['Tc1']:.4g}, Tc2 {result['Tc2']:.4g}, tight {result['tight']}, "
            f"check agrees {result['check']['agrees']}")
    per_run = python_loop_run_time()
    # the sweep's simulated time on the Python loop: runs of 5 s, longer ones where 1.5 T + 1 s > 5 s
    sim_s = sum(max(5.0, 1.5 * (p["Tc1"] + p["Tc2"]) + 1.0) for p in result["curve"]) + 5.0
    python_estimate = per_run * sim_s / 5.0
    wall = median(walls)
    line = summary("tune_example3", wall, "s wall", python_estimate / wall,
                   f"its sweep on the Python-driven loop (~{python_estimate:.0f} s estimated: "
                   f"{per_run:.2f} s per 5 s run)",
                   f"limit {limit:g} N m: Tc1 {result['Tc1']:.4g} s, Tc2 {result['Tc2']:.4g} s, tau_max "
                   f"{[round(x, 1) for x in result['tau_max']]}, 0.85x exceeds: {result['tight']}, "
                   f"independent check agrees: {result['check']['agrees']}; runs {[round(w, 1) for w in walls]} s")
    return {"name": "tune_example3", "line": line, "wall_s": walls, "python_loop_estimate_s": python_estimate,
            "result": {k: result[k] for k in ("Tc1", "Tc2", "tau_max", "settling_time", "tight", "check", "runs")},
            "curve": result["curve"]}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--limit", type=float, default=500.0)
    ap.add_argument("--rounds", type=int, default=2)
    a = ap.parse_args(argv)
    emit(run(a.limit, a.rounds))


if __name__ == "__main__":
    main()
