"""Benchmark 3: many Example 3 runs - runs per second, one process versus all cores.

N cases (``ptsmc_core.montecarlo.sample_cases``: ±20 % on the true plant's masses and rotor
inertias, ±0.5 rad / ±0.5 rad/s on the initial state) of the Example 3 closed loop (Theorem 2,
dt 1e-4 s) over ``--t-end`` seconds each. Measured in the same run:

* serial: ``run_many(cases[:n_serial])`` in this process (a rate: runs per second);
* all cores: ``run_many(cases, "process")`` (ProcessPoolExecutor, one worker per core,
  worker start-up included);
* a distributed engine: ``run_many(cases[:n_dask], "dask")`` on a dask.distributed
  LocalCluster (one single-threaded worker process per core, cluster start-up included), when
  dask is installed - to prove the hand-off works; a real cluster is one ``Client`` away.

The overlapping results are checked identical (bit for bit) across the engines.

    python benchmarks/bench_montecarlo.py [--n 200] [--n-serial 40] [--n-dask 40] [--t-end 1.0] [--no-dask]
"""
from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _common import emit, log, summary

from ptsmc_core.montecarlo import run_many, sample_cases, summarize


def _strip(results):
    return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in results]


def _timed(cases, executor, n_workers):
    t0 = time.perf_counter()
    results = run_many(cases, executor, n_workers=n_workers)
    return time.perf_counter() - t0, results


def run(n: int = 200, n_serial: int = 40, t_end: float = 1.0, dask: bool = True, seed: int = 2024,
        n_dask: int = 40) -> dict:
    workers = os.cpu_count() or 1
    cases = sample_cases(n, seed=seed, t_end=t_end)
    n_serial = min(n_serial, n)
    wall_s, serial = _timed(cases[:n_serial], None, None)
    rate_s = n_serial / wall_s
    log(f"montecarlo serial: {n_serial} runs in {wall_s:.2f} s, {rate_s:.3f} runs/s")
    wall_p, parallel = _timed(cases, "process", workers)
    rate_p = n / wall_p
    log(f"montecarlo process x{workers}: {n} runs in {wall_p:.2f} s, {rate_p:.3f} runs/s")
    identical = _strip(parallel[:n_serial]) == _strip(serial)
    out = {"name": "montecarlo", "n": n, "n_serial": n_serial, "t_end_s": t_end, "workers": workers,
           "serial_runs_per_s": rate_s, "process_runs_per_s": rate_p, "speedup": rate_p / rate_s,
           "process_identical_to_serial": identical, "summary": summarize(parallel)}
    extra = ""
    if dask:
        try:
            import distributed  # noqa: F401
        except ImportError:
            log("montecarlo dask: not installed (pip install 'ptsmc[dist]'); skipped")
            out["dask"] = None
        else:
            n_dask = min(n_dask, n)
            wall_d, dres = _timed(cases[:n_dask], "dask", workers)
            rate_d = n_dask / wall_d
            out["dask_runs_per_s"] = rate_d
            out["n_dask"] = n_dask
            out["dask_identical"] = _strip(dres) == _strip(parallel[:n_dask])
            log(f"montecarlo dask LocalCluster x{workers}: {n_dask} runs in {wall_d:.2f} s, {rate_d:.3f} runs/s, "
                f"identical {out['dask_identical']}")
            extra = (f"dask LocalCluster x{workers} {rate_d:.3g} runs/s on {n_dask} runs "
                     f"(identical results: {out['dask_identical']})")
    out["line"] = summary(
        "montecarlo", rate_p, "runs/s", out["speedup"],
        f"one process {rate_s:.3g} runs/s ({n} Example 3 runs of {t_end:g} s on {workers} cores; "
        f"identical results: {identical})",
        extra,
    )
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200)
    ap.add_argument("--n-serial", type=int, default=40)
    ap.add_argument("--t-end", type=float, default=1.0)
    ap.add_argument("--n-dask", type=int, default=40)
    ap.add_argument("--no-dask", action="store_true")
    a = ap.parse_args(argv)
    emit(run(a.n, a.n_serial, a.t_end, not a.no_dask, n_dask=a.n_dask))


if __name__ == "__main__":
    main()
