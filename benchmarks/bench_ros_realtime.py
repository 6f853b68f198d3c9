"""Benchmark 5: ROS realtime mode at 1 kHz - command latency and late cycles, quiet and loaded.

``sim_robot_node`` (``mode:=realtime``, real_time_factor 1, dt_control 1e-3 s) and
``ptsmc_controller`` on ``params/example4.yaml``, as users run them. The figures are the sim's
own loop-timing diagnostics (no observer on the 1 kHz topics, which would load the machine):

* command latency: from the sim's (latest) publication of a state to the arrival of the
  stamped command that answers it, p50 / p99 / max over each 1 s window;
* late cycles: steps taken on a stale command (the answer to the latest state had not arrived);
* CPU per cycle of each node process (all threads).

Three set-ups, alternated in one run: ``quiet``; ``hog`` (one CPU-bound process beside the
loop); ``hog+sched`` (the same, both nodes with ``thread_priority:=80`` (SCHED_FIFO) and
``cpu_affinity:=[1]``). The comparison (ratio) is the quiet p99 against the 1 ms period.

    python benchmarks/bench_ros_realtime.py [--seconds 8] [--warmup 2] [--rounds 1]
"""
from __future__ import annotations

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _common import emit, log, median, summary
from _ros import cpu_seconds, hog, node_command, processes, use_private_domain

DT = 1e-3
REALTIME = ["mode:=realtime", "real_time_factor:=1.0"]
SCHED = ["thread_priority:=80", "cpu_affinity:=[1]"]
SETUPS = {"quiet": (False, []), "hog": (True, []), "hog+sched": (True, SCHED)}


def windows(seconds: float, warmup: float, pids: tuple[int, ...], startup_timeout: float = 60.0) -> list[dict]:
    """The sim's /diagnostics windows after ``warmup`` s of running, each with the CPU seconds of ``pids``."""
    import time

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor

    use_private_domain()
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    out: list[dict] = []
    try:
        node = rclpy.create_node("bench_realtime_observer", context=ctx)

        def on_diag(msg: DiagnosticArray) -> None:
            for status in msg.status:
                if status.name.startswith("sim_robot"):
                    values = {kv.key: kv.value for kv in status.values}
                    if values.get("command latency p50 [ms]") not in (None, "", "nan"):
                        out.append({**values, "_wall": time.monotonic(), "_cpu": [cpu_seconds(p) for p in pids]})

        node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 10)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        t0 = time.monotonic()
        while time.monotonic() - t0 < startup_timeout + warmup + seconds:
            ex.spin_once(timeout_sec=0.1)
            if out and out[-1]["_wall"] - out[0]["_wall"] >= warmup + seconds:
                break
        ex.shutdown()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    return [w for w in out if w["_wall"] - out[0]["_wall"] >= warmup] if out else []


def realtime(seconds: float, warmup: float, loaded: bool, sched: list[str], log_dir: str | None = None) -> dict:
    with hog(loaded), processes([node_command("sim", REALTIME + sched), node_command("controller", sched)],
                                log_dir) as procs:
        ws = windows(seconds, warmup, tuple(p.pid for p in procs))
    if len(ws) < 2:
        raise RuntimeError(f"too few diagnostics windows ({len(ws)}): the loop did not run")
    ws = ws[1:]  # complete windows only (the first one's CPU baseline comes from its predecessor)
    cycles = sum(int(w["cycles in window"]) for w in ws)
    late = sum(int(w["overruns in window"]) for w in ws)
    steps = float(ws[-1]["t"]) - float(ws[0]["t"])
    cpu = {name: (b - a) / (steps / DT) * 1e6
           for name, a, b in zip(("sim", "controller"), ws[0]["_cpu"], ws[-1]["_cpu"])}
    return {"windows": len(ws), "cycles": cycles, "late_share": late / cycles,
            "p50_ms": median([float(w["command latency p50 [ms]"]) for w in ws]),
            "p99_median_ms": median([float(w["command latency p99 [ms]"]) for w in ws]),
            "p99_worst_ms": max(float(w["command latency p99 [ms]"]) for w in ws),
            "max_ms": max(float(w["command latency max [ms]"]) for w in ws), "cpu_us_per_cycle": cpu}


def run(seconds: float = 8.0, warmup: float = 2.0, rounds: int = 1, log_dir: str | None = None,
        setups: tuple[str, ...] = tuple(SETUPS)) -> dict:
    results: dict[str, list[dict]] = {name: [] for name in setups}
    for r in range(rounds):
        for name in (setups if r % 2 == 0 else setups[::-1]):
            loaded, sched = SETUPS[name]
            try:
                results[name].append(realtime(seconds, warmup, loaded, sched, log_dir))
            except RuntimeError as exc:
                log(f"  {name} failed: {exc}")
                continue
            log(f"ros realtime {name}, round {r + 1}: {results[name][-1]}")
    keys = ("late_share", "p50_ms", "p99_median_ms", "p99_worst_ms", "max_ms")
    agg = {name: {key: median([x[key] for x in v]) for key in keys} for name, v in results.items() if v}
    for name, v in results.items():
        if v:
            agg[name]["cpu_us_per_cycle"] = {side: median([x["cpu_us_per_cycle"][side] for x in v])
                                             for side in ("sim", "controller")}
    if "quiet" not in agg:
        raise RuntimeError("no quiet realtime result")
    q = agg["quiet"]
    others = "; ".join(f"{name}: p99 {a['p99_median_ms']:.3g} ms, late {100 * a['late_share']:.2f} %"
                       for name, a in agg.items() if name != "quiet")
    res = {"name": "ros_realtime", "rounds": rounds, "runs": results, "setups": agg}
    res["line"] = summary(
        "ros_realtime", q["p99_median_ms"], "ms p99 command latency", q["p99_median_ms"] / (DT * 1e3),
        "the 1 ms control period (quiet machine; median over 1 s windows of each window's p99)",
        f"quiet: p50 {q['p50_ms']:.3g} ms, late {100 * q['late_share']:.2f} %, CPU per cycle sim "
        f"{q['cpu_us_per_cycle']['sim']:.0f} us, controller {q['cpu_us_per_cycle']['controller']:.0f} us; {others}")
    return res


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=8.0)
    ap.add_argument("--warmup", type=float, default=2.0)
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--setups", nargs="+", choices=list(SETUPS), default=list(SETUPS))
    ap.add_argument("--log-dir", default=None)
    a = ap.parse_args(argv)
    emit(run(a.seconds, a.warmup, a.rounds, a.log_dir, tuple(a.setups)))


if __name__ == "__main__":
    main()
